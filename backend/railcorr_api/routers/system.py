"""Service routes: health, the study JSON Schema, model presets."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter
from sqlalchemy import text

from railcorr.schema import study_json_schema

from .. import db, schemas, service
from ..deps import RuntimeDep, UserDep
from .common import ERRORS

router = APIRouter(tags=["service"])


@router.get("/api/health", response_model=schemas.Health, summary="Database, broker and worker status")
def health(rt: RuntimeDep) -> dict[str, Any]:
    database = broker = "ok"
    workers = 0
    try:
        with db.session_scope(rt.url, read_only=True) as s:
            s.execute(text("SELECT 1"))
            workers = service.live_workers(s, rt.settings.effective_stale_after_s)
    except Exception as exc:
        database = f"error: {type(exc).__name__}"
    try:
        with rt.celery_app().connection_for_write() as conn:
            conn.ensure_connection(max_retries=1, timeout=2)
    except Exception as exc:
        broker = f"error: {type(exc).__name__}: {exc}"[:300]
    status = "ok" if database == broker == "ok" and workers > 0 else "degraded"
    return {"status": status, "database": database, "broker": broker, "workers": workers,
            "solver_version": service.solver_version()}


@router.get("/api/schema/study", summary="JSON Schema of a study")
def schema_study() -> dict[str, Any]:
    return study_json_schema()


def _presets() -> dict:
    # The models layer holds the presets; railcorr.models loads no FE code
    # on import (lazy attributes), so the API process stays solver-free.
    from railcorr.models.presets import PRESETS

    return PRESETS


@router.get("/api/presets", response_model=list[schemas.Preset], responses=ERRORS,
            summary="Model presets and their defaults")
def presets(user: UserDep) -> list[dict[str, Any]]:
    return [{"preset": n, "description": d, "defaults": cls().model_dump(mode="json")}
            for n, (cls, d) in _presets().items()]
