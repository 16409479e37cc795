"""Service routes: health, the study JSON Schema, model presets."""

from __future__ import annotations

from pathlib import Path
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
    import railcorr

    # railcorr.models.presets is the presets' home once the solver package has
    # it; looked for as a file first, since a failed import would still load
    # railcorr.models (and with it FE code the API process must not import).
    if (Path(railcorr.__file__).parent / "models" / "presets.py").is_file():
        from railcorr.models.presets import PRESETS
    else:
        from railcorr.cli import PRESETS
    return PRESETS


@router.get("/api/presets", response_model=list[schemas.Preset], responses=ERRORS,
            summary="Model presets and their defaults")
def presets(user: UserDep) -> list[dict[str, Any]]:
    return [{"preset": n, "description": d, "defaults": cls().model_dump(mode="json")}
            for n, (cls, d) in _presets().items()]
