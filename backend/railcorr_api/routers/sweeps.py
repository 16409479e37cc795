"""Sweeps: one run per grid point."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Path

from .. import schemas, service
from ..deps import RuntimeDep, SessionDep, UserDep
from .common import ERRORS, ID_MAX, INVALID, invalid, parse_spec

router = APIRouter(tags=["sweeps"])

SweepId = Path(max_length=ID_MAX, description="Sweep id (UUID).")


@router.post("/api/sweeps", status_code=202, response_model=schemas.SweepAccepted, responses={**ERRORS, **INVALID},
             summary="Submit a sweep: one run per grid point")
def submit_sweep(body: schemas.SweepCreate, user: UserDep, session: SessionDep, rt: RuntimeDep) -> dict[str, Any]:
    study = parse_spec(body.spec)
    if study.kind != "sweep":
        raise invalid([{"field": "kind", "message": "must be 'sweep' (single studies go to POST /api/runs)"}])
    sweep, runs = service.create_sweep(session, user.team_id, study, study_id=body.study_id, tags=body.tags,
                                       owner=user.name)
    session.commit()
    for run, needs in runs:
        if needs:
            rt.send(run.id, run.attempts)
    return {"id": sweep.id, "run_ids": [r.id for r, _ in runs]}


@router.get("/api/sweeps", response_model=list[schemas.SweepOut], responses=ERRORS,
            summary="The team's sweeps, newest first (without points)")
def list_sweeps(user: UserDep, session: SessionDep):
    return [service.sweep_to_dict(session, s, with_points=False) for s in service.list_sweeps(session, user.team_id)]


@router.get("/api/sweeps/{sweep_id}", response_model=schemas.SweepOut, responses={**ERRORS, **INVALID},
            summary="One sweep with its points and its table of scalar results")
def get_sweep(user: UserDep, session: SessionDep, sweep_id: str = SweepId):
    return service.sweep_to_dict(session, service.get_sweep(session, user.team_id, sweep_id))


@router.post("/api/sweeps/{sweep_id}/cancel", response_model=schemas.SweepOut, responses={**ERRORS, **INVALID},
             summary="Cancel every unfinished point of a sweep")
def cancel_sweep(user: UserDep, session: SessionDep, sweep_id: str = SweepId):
    sweep = service.cancel_sweep(session, user.team_id, sweep_id)
    return service.sweep_to_dict(session, sweep)
