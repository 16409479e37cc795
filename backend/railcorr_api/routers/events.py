"""Server-sent events: one run, or the team's whole queue (session cookie, bearer token or signed link)."""

from __future__ import annotations

import asyncio
import json
from datetime import timedelta

import anyio
from fastapi import APIRouter, Path, Request
from sse_starlette.sse import EventSourceResponse

from .. import db, service
from ..deps import LinkUserDep, RuntimeDep
from ..models import FINAL_STATUSES, utcnow
from .common import ERRORS, ID_MAX, INVALID

router = APIRouter(tags=["events"])

#: How often a stream looks at the archive, s.
POLL_S = 0.5


def _read(url: str, fn, *args):
    with db.session_scope(url, read_only=True) as s:
        return fn(s, *args)


@router.get("/api/runs/{run_id}/events", responses={**ERRORS, **INVALID},
            summary="Server-sent events of one run: 'run' with the run on every change; ends after a final state")
async def run_events(request: Request, user: LinkUserDep, rt: RuntimeDep,
                     run_id: str = Path(max_length=ID_MAX, description="Run id (UUID).")):
    team_id = user.team_id
    await anyio.to_thread.run_sync(_read, rt.url, service.get_run, team_id, run_id)

    async def stream():
        last = None
        while True:
            snap = await anyio.to_thread.run_sync(_read, rt.url, service.run_snapshot, run_id)
            if snap is None:
                return
            if snap["revision"] != last:
                last = snap["revision"]
                yield {"event": "run", "data": json.dumps(snap)}
            if snap["status"] in FINAL_STATUSES:
                return
            if await request.is_disconnected():
                return
            await asyncio.sleep(POLL_S)

    return EventSourceResponse(stream(), ping=15)


@router.get("/api/events", responses=ERRORS,
            summary="Server-sent events of the team's queue: 'run' with a run whenever one changes")
async def queue_events(request: Request, user: LinkUserDep, rt: RuntimeDep):
    team_id = user.team_id

    async def stream():
        seen: dict[str, int] = {}
        # Look back a little at every poll: commits from other processes can
        # carry an updated_at slightly older than our last poll.
        window = timedelta(seconds=5)
        since = utcnow()
        while not await request.is_disconnected():
            now = utcnow()
            for snap in await anyio.to_thread.run_sync(_read, rt.url, service.runs_changed_since, team_id,
                                                       since - window):
                if seen.get(snap["id"]) != snap["revision"]:
                    seen[snap["id"]] = snap["revision"]
                    yield {"event": "run", "data": json.dumps(snap)}
            since = now
            await asyncio.sleep(POLL_S)

    return EventSourceResponse(stream(), ping=15)
