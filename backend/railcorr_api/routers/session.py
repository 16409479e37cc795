"""Dashboard sign-in: a token exchanged once for an HttpOnly session cookie; and ``/api/me``."""

from __future__ import annotations

from fastapi import APIRouter, HTTPException, Request, Response

from .. import schemas
from ..deps import RuntimeDep, SessionDep, UserDep
from ..security import SESSION_COOKIE, create_web_session, end_web_session, token_for_session, token_row
from .common import ERRORS, INVALID

router = APIRouter(tags=["session"])


def _who(user) -> dict[str, str]:
    return {"user": user.name, "team": user.team.name}


@router.post("/api/session", response_model=schemas.Me, responses={**ERRORS, **INVALID},
             summary="Sign in: exchange a token for the HttpOnly session cookie 'railcorr_session'")
def sign_in(body: schemas.SessionCreate, response: Response, session: SessionDep, rt: RuntimeDep) -> dict[str, str]:
    row = token_row(session, body.token)
    if row is None:
        raise HTTPException(401, "invalid or expired token")
    secret = create_web_session(session, row, rt.settings.session_ttl_s)
    # HttpOnly: no script reads it; SameSite=Strict: no other site's page sends it.
    response.set_cookie(SESSION_COOKIE, secret, max_age=int(rt.settings.session_ttl_s), path="/", httponly=True,
                        samesite="strict", secure=rt.settings.cookie_secure)
    return _who(row.user)


@router.get("/api/session", response_model=schemas.Me, responses=ERRORS,
            summary="Who the session cookie belongs to (401 when signed out)")
def whoami(request: Request, session: SessionDep) -> dict[str, str]:
    row = token_for_session(session, request.cookies.get(SESSION_COOKIE, ""))
    if row is None:
        raise HTTPException(401, "not signed in")
    return _who(row.user)


@router.delete("/api/session", status_code=204, summary="Sign out: end the session and clear its cookie")
def sign_out(request: Request, session: SessionDep, rt: RuntimeDep) -> Response:
    end_web_session(session, request.cookies.get(SESSION_COOKIE, ""))
    response = Response(status_code=204)
    response.delete_cookie(SESSION_COOKIE, path="/", httponly=True, samesite="strict", secure=rt.settings.cookie_secure)
    return response


@router.get("/api/me", response_model=schemas.Me, tags=["service"], responses=ERRORS,
            summary="Who the token (or session) is")
def me(user: UserDep) -> dict[str, str]:
    return _who(user)
