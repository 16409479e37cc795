"""What several routers share: error response documentation and the 422 helpers."""

from __future__ import annotations

from typing import Any

from fastapi import HTTPException
from pydantic import ValidationError

from railcorr.schema import STUDY_ADAPTER, format_validation_error

from .. import schemas

ERRORS = {
    401: {"model": schemas.MessageBody, "description": "Missing, invalid or revoked token (or session, or link)."},
    404: {"model": schemas.MessageBody, "description": "Not found, or it belongs to another team."},
}
INVALID = {422: {"model": schemas.ValidationErrorBody, "description": "Invalid input; each entry names the field and the allowed range."}}

#: Path ids: UUIDs (36 characters); anything longer is not an id of ours.
ID_MAX = 64
#: Largest page offset accepted (a bound the database integer types hold everywhere).
OFFSET_MAX = 2**31 - 1


def invalid(errors: list[dict[str, str]]) -> HTTPException:
    return HTTPException(422, errors)


def parse_spec(spec: dict[str, Any]):
    """A study validated strictly: no bool for a number, no string for a bool (JSON types as written)."""
    import json

    try:
        return STUDY_ADAPTER.validate_json(json.dumps(spec, allow_nan=False), strict=True)
    except ValidationError as exc:
        raise invalid(format_validation_error(exc)) from None
    except ValueError as exc:
        raise invalid([{"field": "(study)", "message": str(exc)}]) from None
