"""Dependencies of the routes: the database session and the current user.

Authentication, in this order: ``Authorization: Bearer TOKEN``; the
``railcorr_session`` cookie (``POST /api/session``); on downloads and event
streams also a signed link (``?exp=&tid=&sig=``, see
:mod:`railcorr_api.security`). The token is never taken from the URL
(``?token=`` was removed: URLs end up in access logs and copied links).
"""

from __future__ import annotations

from typing import Annotated, Iterator

from fastapi import Depends, HTTPException, Request
from sqlalchemy.orm import Session

from . import db
from .models import ApiToken, User
from .runtime import Runtime
from .security import SESSION_COOKIE, needs_touch, token_for_session, token_row, touch_token, verify_link


def get_runtime(request: Request) -> Runtime:
    return request.app.state.runtime


def get_session(request: Request) -> Iterator[Session]:
    """One session per request, committed before the response is sent.

    GET and HEAD get a read-only session (on SQLite a DEFERRED transaction,
    so readers run side by side); every other method an IMMEDIATE one.
    """
    rt = get_runtime(request)
    with db.session_scope(rt.url, read_only=request.method in ("GET", "HEAD")) as session:
        yield session


# scope="function": the commit happens before the response is sent, so a
# client's next request always sees its previous change.
SessionDep = Annotated[Session, Depends(get_session, scope="function")]


def bearer(request: Request) -> str | None:
    header = request.headers.get("authorization", "")
    scheme, _, value = header.partition(" ")
    return value.strip() if scheme.lower() == "bearer" else None


def _unauthorized() -> HTTPException:
    return HTTPException(401, "invalid or expired token", headers={"WWW-Authenticate": "Bearer"})


def _lookup(request: Request, session: Session, allow_link: bool) -> ApiToken | None:
    token = bearer(request)
    row = None
    if token:
        row = token_row(session, token)
    elif request.cookies.get(SESSION_COOKIE):
        row = token_for_session(session, request.cookies[SESSION_COOKIE])
    if row is None and not token and allow_link and "sig" in request.query_params:
        row = verify_link(session, request.url.path, list(request.query_params.multi_items()))
    if row is not None:
        _ = row.user.team  # loaded now: the route may use it after this session closed
    return row


def _resolve(request: Request, session: Session, *, allow_link: bool) -> ApiToken:
    rt = get_runtime(request)
    if request.method in ("GET", "HEAD"):
        row = _lookup(request, session, allow_link)
    else:
        # A writing request looks the token up in a short read-only session of
        # its own, so that its write transaction (on SQLite: the database's
        # write lock) starts only when the route writes, not during
        # authentication and input parsing.
        with db.session_scope(rt.url, read_only=True) as s:
            row = _lookup(request, s, allow_link)
    if row is None:
        raise _unauthorized()
    if needs_touch(row):
        # A short write of its own (the request's session has not written yet,
        # or is read-only), at most once a minute per token.
        try:
            with db.session_scope(rt.url) as s:
                touch_token(s, row.id)
        except Exception:  # bookkeeping only: never fail a request for it
            pass
    request.state.token_id = row.id
    return row


def current_user(request: Request, session: SessionDep) -> User:
    """The user of the bearer token or session cookie, else 401."""
    return _resolve(request, session, allow_link=False).user


def current_user_or_link(request: Request, session: SessionDep) -> User:
    """As :func:`current_user`, or a valid signed link (downloads, event streams)."""
    return _resolve(request, session, allow_link=True).user


UserDep = Annotated[User, Depends(current_user)]
LinkUserDep = Annotated[User, Depends(current_user_or_link)]
RuntimeDep = Annotated[Runtime, Depends(get_runtime)]
