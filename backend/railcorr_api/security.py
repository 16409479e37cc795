"""API tokens: random secrets shown once, stored only as their SHA-256.

A token is ``rc_`` + 43 URL-safe characters (256 random bits), so a plain
SHA-256 (no salt, no slow hash) is enough: the secret cannot be guessed from a
dictionary. Lookup is by the hash's unique index; the final comparison uses
``hmac.compare_digest`` so its timing does not depend on the content.
"""

from __future__ import annotations

import hashlib
import hmac
import secrets

from sqlalchemy import select
from sqlalchemy.orm import Session

from .models import ApiToken, Team, User, utcnow

TOKEN_PREFIX = "rc_"


def hash_token(token: str) -> str:
    """SHA-256 of a token, hex."""
    return hashlib.sha256(token.encode("utf-8")).hexdigest()


def new_token_secret() -> str:
    """A fresh random token (256 bits of entropy)."""
    return TOKEN_PREFIX + secrets.token_urlsafe(32)


def ensure_team_user(session: Session, team_name: str, user_name: str) -> User:
    """The user ``user_name`` of team ``team_name``, both created when new."""
    team = session.scalar(select(Team).where(Team.name == team_name))
    if team is None:
        team = Team(name=team_name)
        session.add(team)
        session.flush()
    user = session.scalar(select(User).where(User.team_id == team.id, User.name == user_name))
    if user is None:
        user = User(team_id=team.id, name=user_name)
        session.add(user)
        session.flush()
    return user


def create_token(session: Session, team_name: str, user_name: str = "admin") -> str:
    """Create a token for ``user_name`` of ``team_name`` (both created when new); returns the secret."""
    user = ensure_team_user(session, team_name, user_name)
    secret = new_token_secret()
    session.add(ApiToken(user_id=user.id, token_sha256=hash_token(secret), prefix=secret[:10]))
    session.flush()
    return secret


def user_for_token(session: Session, token: str) -> User | None:
    """The user a token belongs to, or None when it is unknown or revoked."""
    if not token:
        return None
    digest = hash_token(token)
    row = session.scalar(select(ApiToken).where(ApiToken.token_sha256 == digest))
    if row is None or row.revoked or not hmac.compare_digest(row.token_sha256, digest):
        return None
    now = utcnow()
    # Touch last_used_at at most once a minute: no write on every request.
    last = row.last_used_at
    if last is None or (now - (last if last.tzinfo else last.replace(tzinfo=now.tzinfo))).total_seconds() > 60:
        row.last_used_at = now
    return row.user
