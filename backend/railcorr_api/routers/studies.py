"""Studies: named groups of runs."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, Path

from .. import schemas, service
from ..deps import SessionDep, UserDep
from .common import ERRORS, ID_MAX, INVALID

router = APIRouter(tags=["studies"])


@router.post("/api/studies", status_code=201, response_model=schemas.StudyOut, responses={**ERRORS, **INVALID},
             summary="Create a study (a named group of runs)")
def create_study(body: schemas.StudyCreate, user: UserDep, session: SessionDep) -> dict[str, Any]:
    study = service.create_study(session, user.team_id, body.name, body.description)
    return service.study_to_dict(session, study)


@router.get("/api/studies", response_model=list[schemas.StudyOut], responses=ERRORS,
            summary="The team's studies, newest first")
def list_studies(user: UserDep, session: SessionDep) -> list[dict[str, Any]]:
    return [service.study_to_dict(session, s) for s in service.list_studies(session, user.team_id)]


@router.get("/api/studies/{study_id}", response_model=schemas.StudyOut, responses={**ERRORS, **INVALID},
            summary="One study")
def get_study(user: UserDep, session: SessionDep, study_id: str = Path(max_length=ID_MAX)) -> dict[str, Any]:
    return service.study_to_dict(session, service.get_study(session, user.team_id, study_id))
