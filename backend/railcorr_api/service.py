"""The service layer: every rule of the archive, independent of HTTP.

Routes (``api.py``) and the worker (``railcorr_worker``) call these
functions with a SQLAlchemy session. Conventions:

* Every run belongs to a team; a lookup of another team's run is
  :class:`NotFound` (the API answers 404, never 403, so ids do not leak).
* ``Run.revision`` is incremented on every change; event streams compare it.
* The run state machine lives here and only here (:class:`RunStatus`):
  :func:`create_run`, :func:`claim_run`, :func:`record_progress`,
  :func:`heartbeat`, :func:`finish_run`, :func:`cancel_run`,
  :func:`retry_run` and :func:`reap` are conditional UPDATEs ("compare and
  set" on status, attempt and the cancel flag), so two processes can never
  both win. An acknowledged cancel always wins over a finishing worker.
* Delivery has an outbox: ``Run.sent_at`` is null until the message of the
  current attempt was handed to the broker; :func:`reap` hands back every
  queued run not known delivered, to be sent again (a claim is idempotent:
  a second message for the same attempt does nothing).
"""

from __future__ import annotations

import hashlib
import json
import math
import re
from datetime import datetime, timedelta, timezone
from typing import Any, Callable, Iterable

import numpy as np
from sqlalchemy import and_, delete, func, or_, select, update
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session, selectinload, undefer

import railcorr
from railcorr.results import ResultItem, StudyResult, scalar_summary
from railcorr.schema import canonical_study_json

from .export import formats_for  # export imports .npy, never this module: no cycle
from .models import (
    FINAL_STATUSES,
    IN_FLIGHT_STATUSES,
    ResultArrayRow,
    ResultItemRow,
    Run,
    RunParam,
    RunStatus,
    RunTag,
    Study,
    Sweep,
    SweepPoint,
    WorkerBeat,
    utcnow,
)
from .npy import array_to_npy, npy_to_array  # noqa: F401  (re-exported: older callers import them from here)

Q, R, S, F, C = (RunStatus.queued.value, RunStatus.running.value, RunStatus.succeeded.value,
                 RunStatus.failed.value, RunStatus.cancelled.value)

#: Enqueue callback: (run_id, attempt) -> None; sends the Celery message.
Enqueue = Callable[[str, int], None]


class NotFound(Exception):
    """The object does not exist or belongs to another team."""


class Conflict(Exception):
    """The request does not fit the object's state (e.g. retrying a succeeded run)."""


def solver_version() -> str:
    """Version of the installed solver (part of every cache key)."""
    return railcorr.SOLVER_VERSION


def as_utc(value: datetime | None) -> datetime | None:
    """A timezone-aware UTC datetime (SQLite hands back naive ones, which are UTC here)."""
    if value is None:
        return None
    return value if value.tzinfo else value.replace(tzinfo=timezone.utc)


def iso(value: datetime | None) -> str | None:
    """ISO 8601 UTC text of a datetime, or None."""
    value = as_utc(value)
    return value.isoformat().replace("+00:00", "Z") if value else None


def cache_key(canonical_json: str, version: str) -> str:
    """SHA-256 of the canonical study JSON and the solver version."""
    return hashlib.sha256(f"{version}\n{canonical_json}".encode("utf-8")).hexdigest()


def flatten_params(spec: Any, prefix: str = "") -> list[tuple[str, str, float | None]]:
    """Scalar leaves of a spec as ``(dotted path, text, number or None)`` (lists are skipped)."""
    out: list[tuple[str, str, float | None]] = []
    if isinstance(spec, dict):
        for key, value in spec.items():
            out.extend(flatten_params(value, f"{prefix}{key}."))
        return out
    if isinstance(spec, list):
        return out
    path = prefix[:-1]
    if spec is None:
        return out
    if isinstance(spec, bool):
        return [(path, "true" if spec else "false", None)]
    if isinstance(spec, (int, float)):
        return [(path, format(spec, "g") if isinstance(spec, float) else str(spec), float(spec))]
    return [(path, str(spec)[:200], None)]


# --------------------------------------------------------------------------
# Runs
# --------------------------------------------------------------------------
def run_to_dict(run: Run) -> dict[str, Any]:
    """The API form of a run (docs/api-contract.md)."""
    elapsed = run.elapsed_s
    if elapsed is None and run.started_at is not None:
        end = as_utc(run.finished_at) or utcnow()
        elapsed = max((end - as_utc(run.started_at)).total_seconds(), 0.0)
    return {
        "id": run.id,
        "kind": run.kind,
        "status": run.status,
        "progress": float(run.progress or 0.0),
        "phase": run.phase,
        "spec": run.spec,
        "error": run.error,
        "solver_version": run.solver_version,
        "created_at": iso(run.created_at),
        "started_at": iso(run.started_at),
        "finished_at": iso(run.finished_at),
        "elapsed_s": float(elapsed or 0.0),
        "cached": bool(run.cached),
        "cached_from": run.cached_from_id,
        "tags": list(run.tags or []),
        "notes": run.notes or "",
        "study_id": run.study_id,
        "sweep_id": run.sweep_id,
        "attempts": run.attempts,
        "revision": run.revision,
        "cancel_requested": bool(run.cancel_requested),
        "owner": run.owner,
    }


def _check_study(session: Session, team_id: int, study_id: str | None) -> None:
    if study_id is None:
        return
    study = session.get(Study, study_id)
    if study is None or study.team_id != team_id:
        raise NotFound(f"study {study_id}")


def _clean_tags(tags: Iterable[str]) -> list[str]:
    seen: list[str] = []
    for tag in tags:
        tag = str(tag).strip()
        if tag and tag not in seen:
            seen.append(tag)
    return seen


def _set_tags(session: Session, run: Run, tags: list[str]) -> None:
    run.tags = tags
    session.execute(delete(RunTag).where(RunTag.run_id == run.id))
    session.add_all(RunTag(run_id=run.id, tag=t) for t in tags)


def create_run(
    session: Session,
    team_id: int,
    study: Any,
    *,
    study_id: str | None = None,
    sweep_id: str | None = None,
    tags: Iterable[str] = (),
    notes: str = "",
    fresh: bool = False,
    dedupe: bool = False,
    owner: str | None = None,
) -> tuple[Run, bool]:
    """Add a run of a validated (non-sweep) study; returns ``(run, needs_enqueue)``.

    A cache hit (same canonical spec and solver version as a succeeded run
    of the team, and ``fresh`` false) is created ``succeeded`` at once with
    ``cached`` true and points at the original's results. With ``dedupe``
    (and not ``fresh``), an identical run of the team still queued or running
    is returned instead of a new one (``needs_enqueue`` false): the caller
    tells the client through ``cached_from``. A unique index on
    ``(team_id, inflight_key)`` makes this hold for concurrent submissions.
    The caller commits and then enqueues when ``needs_enqueue``.
    """
    _check_study(session, team_id, study_id)
    canonical = canonical_study_json(study)
    version = solver_version()
    key = cache_key(canonical, version)
    spec = json.loads(canonical)
    now = utcnow()
    run = Run(
        team_id=team_id,
        study_id=study_id,
        sweep_id=sweep_id,
        kind=study.kind,
        spec=spec,
        cache_key=key,
        solver_version=version,
        notes=notes or "",
        created_at=now,
        queued_at=now,
        updated_at=now,
        status=Q,
        owner=owner,
    )
    source = None
    if not fresh:
        source = session.scalar(
            select(Run)
            .where(Run.team_id == team_id, Run.cache_key == key, Run.status == S, Run.cached.is_(False))
            .order_by(Run.finished_at.desc())
            .limit(1)
        )
    if source is not None:
        run.status = S
        run.cached = True
        run.cached_from_id = source.id
        run.progress = 1.0
        run.phase = "served from the archive"
        run.summary = source.summary
        run.elapsed_s = source.elapsed_s
        run.started_at = now
        run.finished_at = now
        session.add(run)
        session.flush()
    elif dedupe and not fresh:
        existing = _in_flight(session, team_id, key)
        if existing is not None:
            return existing, False
        run.inflight_key = key
        try:
            with session.begin_nested():
                session.add(run)
                session.flush()
        except IntegrityError:
            # An identical submission committed meanwhile: answer with it.
            existing = _in_flight(session, team_id, key)
            if existing is None:
                raise
            return existing, False
    else:
        session.add(run)
        session.flush()
    _set_tags(session, run, _clean_tags(tags))
    session.add_all(RunParam(run_id=run.id, path=p, value_text=t, value_num=n) for p, t, n in flatten_params(spec))
    session.flush()
    return run, source is None


def _in_flight(session: Session, team_id: int, key: str) -> Run | None:
    return session.scalar(select(Run).where(Run.team_id == team_id, Run.inflight_key == key,
                                            Run.status.in_(IN_FLIGHT_STATUSES)))


#: Shortest id prefix accepted for a run or sweep (the 8 characters the dashboard shows).
SHORT_ID_MIN = 8


def _by_prefix(session: Session, model: Any, team_id: int, ident: str, what: str) -> Any:
    """The row of the team whose id starts with ``ident`` (at least SHORT_ID_MIN characters)."""
    if len(ident) < SHORT_ID_MIN or len(ident) >= 36 or not re.fullmatch(r"[0-9a-fA-F-]+", ident):
        raise NotFound(f"{what} {ident}")
    rows = session.scalars(select(model).where(model.team_id == team_id, model.id.like(f"{ident.lower()}%")).limit(2)).all()
    if not rows:
        raise NotFound(f"{what} {ident}")
    if len(rows) > 1:
        raise Conflict(f"{what} id {ident} is ambiguous: give more characters")
    return rows[0]


def get_run(session: Session, team_id: int, run_id: str) -> Run:
    """The run ``run_id`` (full id, or a prefix of at least 8 characters) of the team, else :class:`NotFound`."""
    run = session.get(Run, run_id)
    if run is None and len(run_id) < 36:
        return _by_prefix(session, Run, team_id, run_id, "run")
    if run is None or run.team_id != team_id:
        raise NotFound(f"run {run_id}")
    return run


def parse_param_filter(text: str) -> tuple[str, str]:
    """``"model.constraint=3"`` -> ``("model.constraint", "3")``; ValueError when malformed."""
    path, sep, value = text.partition("=")
    path, value = path.strip(), value.strip()
    if not sep or not path:
        raise ValueError("param must be PATH=VALUE, e.g. model.constraint=3")
    return path, value


_PARAM_OPS = (">=", "<=", "!=", ">", "<", "=")


def parse_param_condition(text: str) -> tuple[str, str, str]:
    """``"speed_kmh>100"`` -> ``("speed_kmh", ">", "100")``; operators >=, <=, !=, >, <, =.

    The comparison operators need a number; ValueError (naming the form) otherwise.
    """
    at = min(((text.find(op), -len(op), op) for op in _PARAM_OPS if op in text), default=None)
    if at is None:
        raise ValueError("param must be PATH=VALUE or PATH>VALUE (also >=, <, <=, !=), e.g. speed_kmh>100")
    pos, _, op = at
    path, value = text[:pos].strip(), text[pos + len(op):].strip()
    if not path or not value:
        raise ValueError("param must be PATH=VALUE or PATH>VALUE (also >=, <, <=, !=), e.g. speed_kmh>100")
    if op not in ("=", "!="):
        try:
            number = float(value)
        except ValueError:
            raise ValueError(f"param {path}{op}{value}: {op} needs a number") from None
        if not math.isfinite(number):
            raise ValueError(f"param {path}{op}{value}: {op} needs a finite number")
    return path, op, value


#: Sort keys of list_runs ("-KEY" for descending).
RUN_SORT_KEYS = ("created_at", "kind", "status", "elapsed_s", "owner", "progress")


def escape_like(text: str) -> str:
    """``text`` with the LIKE wildcards ``%`` and ``_`` (and the escape ``\\``) escaped: matched literally."""
    return text.replace("\\", "\\\\").replace("%", "\\%").replace("_", "\\_")


def list_runs(
    session: Session,
    team_id: int,
    *,
    kind: str | None = None,
    status: str | None = None,
    tag: str | None = None,
    study_id: str | None = None,
    sweep_id: str | None = None,
    created_after: datetime | None = None,
    created_before: datetime | None = None,
    params: list[str] | None = None,
    q: str | None = None,
    limit: int = 50,
    offset: int = 0,
    sort: str | None = None,
) -> tuple[list[Run], int]:
    """Runs of a team matching every given filter, newest first (or by ``sort``), and the total count.

    ``params``: ``PATH=VALUE`` or a range ``PATH>VALUE`` (>=, <, <=, != too) on the validated spec.
    """
    conds = [Run.team_id == team_id]
    if kind:
        conds.append(Run.kind == kind)
    if status:
        conds.append(Run.status.in_([s.strip() for s in status.split(",") if s.strip()]))
    if tag:
        conds.append(select(RunTag.run_id).where(RunTag.run_id == Run.id, RunTag.tag == tag).exists())
    if study_id:
        conds.append(Run.study_id == study_id)
    if sweep_id:
        conds.append(Run.sweep_id == sweep_id)
    if created_after:
        conds.append(Run.created_at >= created_after)
    if created_before:
        conds.append(Run.created_at <= created_before)
    for text in params or []:
        path, op, value = parse_param_condition(text)
        if op in (">", ">=", "<", "<="):
            number = float(value)
            cmp = {">": RunParam.value_num > number, ">=": RunParam.value_num >= number,
                   "<": RunParam.value_num < number, "<=": RunParam.value_num <= number}[op]
            conds.append(select(RunParam.run_id).where(RunParam.run_id == Run.id, RunParam.path == path, cmp).exists())
            continue
        match = RunParam.value_text == value
        try:
            number = float(value)
        except ValueError:
            number = None
        if number is not None and math.isfinite(number):
            # Relative tolerance: 140 matches 140.0 and 1e8 matches 100000000.0.
            tol = 1e-9 * max(abs(number), 1e-300)
            match = or_(match, and_(RunParam.value_num >= number - tol, RunParam.value_num <= number + tol))
        if value.lower() in ("true", "false"):
            match = or_(match, RunParam.value_text == value.lower())
        cond = select(RunParam.run_id).where(RunParam.run_id == Run.id, RunParam.path == path, match).exists()
        conds.append(~cond if op == "!=" else cond)
    if q:
        like = f"%{escape_like(q.lower())}%"
        conds.append(
            or_(
                func.lower(Run.notes).like(like, escape="\\"),
                select(RunTag.run_id).where(RunTag.run_id == Run.id,
                                            func.lower(RunTag.tag).like(like, escape="\\")).exists(),
            )
        )
    where = and_(*conds)
    total = session.scalar(select(func.count()).select_from(Run).where(where)) or 0
    order = [Run.created_at.desc(), Run.id.desc()]
    if sort:
        key = sort.lstrip("-")
        if key not in RUN_SORT_KEYS:
            raise ValueError(f"sort must be one of {', '.join(RUN_SORT_KEYS)}, optionally with a leading - (descending)")
        column = getattr(Run, key)
        order = [column.desc() if sort.startswith("-") else column.asc(), *order]
    rows = session.scalars(select(Run).where(where).order_by(*order).limit(limit).offset(offset)).all()
    return list(rows), int(total)


def patch_run(session: Session, team_id: int, run_id: str, tags: list[str] | None, notes: str | None) -> Run:
    """Replace a run's tags and/or notes."""
    run = get_run(session, team_id, run_id)
    if tags is not None:
        _set_tags(session, run, _clean_tags(tags))
    if notes is not None:
        run.notes = notes
    run.revision += 1
    run.updated_at = utcnow()
    session.flush()
    return run


def cancel_run(session: Session, team_id: int, run_id: str) -> Run:
    """Cancel a run: a queued one at once, a running one by the flag its worker polls.

    Each branch is a compare-and-set on the status it acts on, tried in the
    order a run moves (queued, then running), so a claim between the two is
    caught by the second; a requeue by the reaper meanwhile makes it try
    again. The answer is acknowledged (``status`` cancelled, or
    ``cancel_requested`` true) only when a flag was really set, and then the
    run ends ``cancelled`` (:func:`finish_run`, :func:`reap`). A run already
    in a final state is returned unchanged.
    """
    run = get_run(session, team_id, run_id)
    for _ in range(5):
        now = utcnow()
        done = session.execute(
            update(Run)
            .where(Run.id == run.id, Run.status == Q)
            .values(status=C, cancel_requested=True, finished_at=now, phase="cancelled", inflight_key=None,
                    revision=Run.revision + 1, updated_at=now)
        ).rowcount
        if not done:
            done = session.execute(
                update(Run)
                .where(Run.id == run.id, Run.status == R)
                .values(cancel_requested=True, phase="cancel requested", revision=Run.revision + 1, updated_at=now)
            ).rowcount
        session.flush()
        session.refresh(run)
        if done or run.status in FINAL_STATUSES:
            break
    return run


def retry_run(session: Session, team_id: int, run_id: str) -> Run:
    """Queue a failed or cancelled run again as a new attempt (same id); old results are dropped."""
    run = get_run(session, team_id, run_id)
    if run.status not in (F, C):
        raise Conflict(f"only a failed or cancelled run can be retried (this one is {run.status})")
    now = utcnow()
    session.execute(delete(ResultItemRow).where(ResultItemRow.run_id == run.id))
    result = session.execute(
        update(Run)
        .where(Run.id == run.id, Run.status == run.status, Run.attempts == run.attempts)
        .values(status=Q, attempts=Run.attempts + 1, cancel_requested=False, error=None, progress=0.0,
                phase="queued (retry)", started_at=None, finished_at=None, heartbeat_at=None, summary=None,
                elapsed_s=None, worker=None, queued_at=now, sent_at=None, revision=Run.revision + 1,
                updated_at=now)
    )
    if result.rowcount != 1:
        raise Conflict("the run changed meanwhile; try again")
    session.flush()
    session.refresh(run)
    return run


def mark_sent(session: Session, run_id: str, attempt: int) -> None:
    """Outbox: the message of ``attempt`` reached the broker (set after the send returned)."""
    session.execute(update(Run).where(Run.id == run_id, Run.attempts == attempt, Run.status == Q)
                    .values(sent_at=utcnow()))


def mark_send_failed(session: Session, run_id: str, attempt: int, reason: str) -> None:
    """Outbox: the send failed; the run stays ``queued`` and the reaper sends it again.

    (It used to be failed at once; a broker outage must not lose runs.)
    """
    now = utcnow()
    session.execute(
        update(Run).where(Run.id == run_id, Run.attempts == attempt, Run.status == Q)
        .values(sent_at=None, phase=f"queued; waiting for the broker ({reason[:120]})",
                revision=Run.revision + 1, updated_at=now)
    )


# Older name, kept for callers outside this package.
mark_enqueue_failed = mark_send_failed


# --------------------------------------------------------------------------
# Worker side of the state machine (railcorr_worker.tasks only orchestrates)
# --------------------------------------------------------------------------
def _ours(run_id: str, attempt: int):
    return update(Run).where(Run.id == run_id, Run.status == R, Run.attempts == attempt)


def claim_run(session: Session, run_id: str, attempt: int, worker: str) -> dict[str, Any] | None:
    """``queued -> running`` for ``attempt``; returns the spec, or None when the run is not ours to take.

    Idempotent: a duplicate or stale message (the outbox may send twice)
    finds the run no longer ``queued`` with that attempt and does nothing.
    """
    now = utcnow()
    claimed = session.execute(
        update(Run).where(Run.id == run_id, Run.status == Q, Run.attempts == attempt,
                          Run.cancel_requested.is_(False))
        .values(status=R, started_at=now, heartbeat_at=now, worker=worker, phase="starting", progress=0.0,
                sent_at=func.coalesce(Run.sent_at, now), revision=Run.revision + 1, updated_at=now)
    ).rowcount
    if not claimed:
        return None
    return session.scalar(select(Run.spec).where(Run.id == run_id))


def record_progress(session: Session, run_id: str, attempt: int, fraction: float, phase: str) -> bool:
    """Write progress, phase and heartbeat; True when the worker should go on (still ours, no cancel)."""
    now = utcnow()
    res = session.execute(_ours(run_id, attempt).values(
        progress=min(max(float(fraction), 0.0), 1.0), phase=str(phase)[:200], heartbeat_at=now,
        revision=Run.revision + 1, updated_at=now))
    if res.rowcount != 1:
        return False
    return not session.scalar(select(Run.cancel_requested).where(Run.id == run_id))


def heartbeat(session: Session, run_id: str, attempt: int) -> bool:
    """Refresh the heartbeat of the attempt that holds the run; False when it is not ours any more."""
    return session.execute(_ours(run_id, attempt).values(heartbeat_at=utcnow())).rowcount == 1


def should_stop(session: Session, run_id: str, attempt: int) -> bool:
    """True when the attempt must stop: cancel requested, or the run is no longer ours."""
    row = session.execute(select(Run.status, Run.attempts, Run.cancel_requested).where(Run.id == run_id)).first()
    return row is None or bool(row.cancel_requested) or row.status != R or row.attempts != attempt


# --------------------------------------------------------------------------
# Worker liveness (/api/health)
# --------------------------------------------------------------------------
def worker_beat(session: Session, name: str) -> None:
    """Record that worker ``name`` is alive now."""
    now = utcnow()
    if session.execute(update(WorkerBeat).where(WorkerBeat.name == name).values(seen_at=now)).rowcount == 0:
        try:
            with session.begin_nested():
                session.add(WorkerBeat(name=name, started_at=now, seen_at=now))
        except IntegrityError:
            session.execute(update(WorkerBeat).where(WorkerBeat.name == name).values(seen_at=now))


def forget_worker(session: Session, name: str) -> None:
    """A worker shutting down cleanly removes its row."""
    session.execute(delete(WorkerBeat).where(WorkerBeat.name == name))


def live_workers(session: Session, within_s: float) -> int:
    """Workers seen within the last ``within_s`` seconds (older rows are dropped)."""
    cutoff = utcnow() - timedelta(seconds=within_s)
    return int(session.scalar(select(func.count()).select_from(WorkerBeat).where(WorkerBeat.seen_at >= cutoff)) or 0)


# --------------------------------------------------------------------------
# Studies
# --------------------------------------------------------------------------
def create_study(session: Session, team_id: int, name: str, description: str = "") -> Study:
    study = Study(team_id=team_id, name=name, description=description)
    session.add(study)
    session.flush()
    return study


def list_studies(session: Session, team_id: int) -> list[Study]:
    return list(session.scalars(select(Study).where(Study.team_id == team_id).order_by(Study.created_at.desc())))


def get_study(session: Session, team_id: int, study_id: str) -> Study:
    study = session.get(Study, study_id)
    if study is None or study.team_id != team_id:
        raise NotFound(f"study {study_id}")
    return study


def study_to_dict(session: Session, study: Study) -> dict[str, Any]:
    count = session.scalar(select(func.count()).select_from(Run).where(Run.study_id == study.id)) or 0
    return {
        "id": study.id,
        "name": study.name,
        "description": study.description,
        "created_at": iso(study.created_at),
        "run_count": int(count),
    }


# --------------------------------------------------------------------------
# Sweeps
# --------------------------------------------------------------------------
def create_sweep(
    session: Session, team_id: int, sweep_study: Any, *, study_id: str | None, tags: Iterable[str],
    owner: str | None = None,
) -> tuple[Sweep, list[tuple[Run, bool]]]:
    """Fan a validated sweep out into one run per grid point (each one may be a cache hit)."""
    _check_study(session, team_id, study_id)
    tags = _clean_tags(tags)
    sweep = Sweep(team_id=team_id, study_id=study_id, spec=json.loads(canonical_study_json(sweep_study)), tags=tags)
    session.add(sweep)
    session.flush()
    runs = []
    for index, (assignment, point) in enumerate(sweep_study.points()):
        run, needs = create_run(session, team_id, point, study_id=study_id, sweep_id=sweep.id, tags=tags, owner=owner)
        session.add(SweepPoint(sweep_id=sweep.id, index=index, assignment=assignment, run_id=run.id))
        runs.append((run, needs))
    session.flush()
    return sweep, runs


def list_sweeps(session: Session, team_id: int) -> list[Sweep]:
    return list(session.scalars(select(Sweep).where(Sweep.team_id == team_id).order_by(Sweep.created_at.desc())))


def run_snapshot(session: Session, run_id: str) -> dict[str, Any] | None:
    """The API form of a run by id (no team check: the event routes checked it first), or None."""
    run = session.get(Run, run_id)
    return run_to_dict(run) if run is not None else None


def runs_changed_since(session: Session, team_id: int, since: datetime) -> list[dict[str, Any]]:
    """The team's runs changed at or after ``since``, oldest change first (the queue event stream)."""
    rows = session.scalars(select(Run).where(Run.team_id == team_id, Run.updated_at >= since)
                           .order_by(Run.updated_at)).all()
    return [run_to_dict(r) for r in rows]


def get_sweep(session: Session, team_id: int, sweep_id: str) -> Sweep:
    sweep = session.get(Sweep, sweep_id)
    if sweep is None and len(sweep_id) < 36:
        return _by_prefix(session, Sweep, team_id, sweep_id, "sweep")
    if sweep is None or sweep.team_id != team_id:
        raise NotFound(f"sweep {sweep_id}")
    return sweep


def cancel_sweep(session: Session, team_id: int, sweep_id: str) -> Sweep:
    """Cancel every unfinished point of a sweep (finished points keep their results)."""
    sweep = get_sweep(session, team_id, sweep_id)
    run_ids = session.scalars(
        select(Run.id).join(SweepPoint, SweepPoint.run_id == Run.id)
        .where(SweepPoint.sweep_id == sweep.id, Run.status.in_(IN_FLIGHT_STATUSES))
    ).all()
    for run_id in run_ids:
        cancel_run(session, team_id, run_id)
    return sweep


def sweep_status(statuses: list[str]) -> str:
    """Status of a sweep from its points: running while any is unfinished, else succeeded/failed/cancelled."""
    if not statuses:
        return "succeeded"
    if any(s == "running" for s in statuses):
        return "running"
    if any(s == "queued" for s in statuses):
        return "running" if any(s in FINAL_STATUSES for s in statuses) else "queued"
    if all(s == "succeeded" for s in statuses):
        return "succeeded"
    if any(s == "failed" for s in statuses):
        return "failed"
    return "cancelled"


def sweep_to_dict(session: Session, sweep: Sweep, with_points: bool = True) -> dict[str, Any]:
    """The API form of a sweep, with its points and its table of scalar results."""
    pts = session.execute(
        select(SweepPoint, Run).join(Run, Run.id == SweepPoint.run_id).where(SweepPoint.sweep_id == sweep.id)
        .order_by(SweepPoint.index)
    ).all()
    statuses = [run.status for _, run in pts]
    out: dict[str, Any] = {
        "id": sweep.id,
        "spec": sweep.spec,
        "study_id": sweep.study_id,
        "tags": list(sweep.tags or []),
        "created_at": iso(sweep.created_at),
        "status": sweep_status(statuses),
        "point_count": len(pts),
        "done_count": sum(1 for s in statuses if s in FINAL_STATUSES),
    }
    if with_points:
        out["points"] = [
            {"index": p.index, "assignment": p.assignment, "run_id": r.id, "status": r.status,
             "progress": float(r.progress or 0.0)}
            for p, r in pts
        ]
        table = []
        for p, r in pts:
            if r.status != "succeeded":
                continue
            row: dict[str, Any] = {f"grid.{k}": v for k, v in p.assignment.items()}
            row["run_id"] = r.id
            row.update(scalar_summary(r.summary or {}))
            table.append(row)
        out["table"] = table
    return out


# --------------------------------------------------------------------------
# Results
# --------------------------------------------------------------------------
def _json_safe(value: Any) -> Any:
    """Plain JSON of a summary or meta (NumPy scalars/arrays converted, non-finite -> None)."""
    if isinstance(value, dict):
        return {str(k): _json_safe(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(v) for v in value]
    if isinstance(value, np.ndarray):
        return _json_safe(value.tolist())
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, complex):
        return {"re": value.real, "im": value.imag}
    return value


def result_rows(result: StudyResult) -> list[ResultItemRow]:
    """Database rows of a study result's items (not yet attached to a run)."""
    rows = []
    for position, item in enumerate(result.items):
        row = ResultItemRow(position=position, name=item.name, type=item.type, meta=_json_safe(item.meta))
        for apos, (name, array) in enumerate(item.arrays.items()):
            arr = np.asarray(array)
            row.arrays.append(
                ResultArrayRow(position=apos, name=name, dtype=arr.dtype.str, shape=list(arr.shape),
                               nbytes=int(arr.nbytes), data=array_to_npy(arr))
            )
        rows.append(row)
    return rows


def finish_run(
    session: Session,
    run_id: str,
    attempt: int,
    *,
    status: str,
    result: StudyResult | None = None,
    error: str | None = None,
    elapsed_s: float | None = None,
) -> bool:
    """Write a run's final state and (on success) its results in the session's transaction.

    Only the attempt that holds the run (``running`` with this attempt
    number) may finish it; returns False, writing nothing, otherwise (the run
    was reaped and requeued meanwhile). A cancel acknowledged before this
    write wins: the run ends ``cancelled`` without results, whatever the
    solver said (both writes are compare-and-set on the same row, so one of
    them sees the other). The caller commits once: results and state land
    together or not at all.
    """
    now = utcnow()
    common: dict[str, Any] = dict(finished_at=now, revision=Run.revision + 1, updated_at=now, elapsed_s=elapsed_s,
                                  heartbeat_at=now, inflight_key=None)
    values = dict(common, status=status, error=error)
    if status == S:
        values.update(progress=1.0, phase="done", summary=_json_safe(result.summary if result else {}))
    else:
        values.update(phase=str(status))
    claimed = session.execute(_ours(run_id, attempt).where(Run.cancel_requested.is_(False)).values(**values))
    if claimed.rowcount != 1:
        cancelled = session.execute(_ours(run_id, attempt).where(Run.cancel_requested.is_(True))
                                    .values(**common, status=C, phase="cancelled", error=None))
        session.flush()
        return cancelled.rowcount == 1
    if status == S and result is not None:
        session.execute(delete(ResultItemRow).where(ResultItemRow.run_id == run_id))
        for row in result_rows(result):
            row.run_id = run_id
            session.add(row)
    session.flush()
    return True


def result_source_id(run: Run) -> str:
    """The run whose stored results a run shows (the original, for a cache hit)."""
    return run.cached_from_id or run.id


SUMMARY_ITEM = "summary"


def list_results(session: Session, run: Run) -> list[dict[str, Any]]:
    """``[{"name", "type", "formats", "arrays"}]`` of a run; ``summary`` first when the run succeeded."""
    out = []
    if run.status == S:
        out.append({"name": SUMMARY_ITEM, "type": "table", "formats": ["json"], "arrays": []})
    rows = session.scalars(
        select(ResultItemRow).options(selectinload(ResultItemRow.arrays))
        .where(ResultItemRow.run_id == result_source_id(run)).order_by(ResultItemRow.position)
    ).all()
    for row in rows:
        shapes = {a.name: a.shape for a in row.arrays}
        out.append({
            "name": row.name,
            "type": row.type,
            "formats": formats_for(row.type, row.meta, shapes),
            "arrays": [{"name": a.name, "dtype": a.dtype, "shape": a.shape} for a in row.arrays],
        })
    return out


def load_item(session: Session, run: Run, name: str, arrays: list[str] | None = None) -> ResultItem:
    """A stored result item with its arrays (only ``arrays`` if given); :class:`NotFound` if absent."""
    if name == SUMMARY_ITEM:
        if run.status != "succeeded":
            raise NotFound(f"result {name}")
        return ResultItem(name=SUMMARY_ITEM, type="table", meta={"summary": run.summary or {}, "rows": [scalar_summary(run.summary or {})]})
    row = session.scalar(
        select(ResultItemRow).where(ResultItemRow.run_id == result_source_id(run), ResultItemRow.name == name)
    )
    if row is None:
        raise NotFound(f"result {name}")
    stmt = select(ResultArrayRow).options(undefer(ResultArrayRow.data)).where(ResultArrayRow.item_id == row.id)
    if arrays is not None:
        stmt = stmt.where(ResultArrayRow.name.in_(arrays))
    loaded = {a.name: npy_to_array(a.data) for a in session.scalars(stmt.order_by(ResultArrayRow.position))}
    return ResultItem(name=row.name, type=row.type, arrays=loaded, meta=row.meta or {})


# --------------------------------------------------------------------------
# Lost runs (dead workers)
# --------------------------------------------------------------------------
def reap(
    session: Session,
    *,
    stale_after_s: float,
    max_attempts: int,
    resend_after_s: float = 300.0,
    send_grace_s: float = 2.0,
) -> list[tuple[str, int]]:
    """One pass of the reaper; returns ``[(run_id, attempt)]`` to send after commit.

    1. Every ``running`` run whose heartbeat is older than ``stale_after_s``
       (its worker died): with a pending cancel it ends ``cancelled``; with
       attempts left it goes back to ``queued`` as the next attempt, *unsent*;
       else it ends ``failed`` with the reason.
    2. The outbox: every ``queued`` run whose message is not known delivered
       (``sent_at`` null, committed over ``send_grace_s`` ago) or was sent
       over ``resend_after_s`` ago and never claimed (a broker that lost it).

    The caller commits, then sends each and records the outcome
    (:func:`mark_sent` / :func:`mark_send_failed`): a requeue is committed
    before its send, and a failed send leaves the run queued and unsent, so
    the next pass tries again. Nothing is ever left queued with no message.
    """
    now = utcnow()
    cutoff = now - timedelta(seconds=stale_after_s)
    lost = session.execute(
        select(Run.id, Run.attempts, Run.cancel_requested, Run.heartbeat_at, Run.worker)
        .where(Run.status == R, or_(Run.heartbeat_at < cutoff, Run.heartbeat_at.is_(None)))
    ).all()
    for run_id, attempts, cancel, heartbeat_at, worker in lost:
        base = update(Run).where(Run.id == run_id, Run.status == R, Run.attempts == attempts)
        silent = f"worker {worker or '?'} stopped answering (no heartbeat for over {stale_after_s:g} s)"
        if cancel:
            values = dict(status=C, finished_at=now, phase="cancelled", error=None, inflight_key=None)
        elif attempts < max_attempts:
            values = dict(status=Q, attempts=attempts + 1, progress=0.0,
                          phase=f"requeued: {silent}", started_at=None, heartbeat_at=None, worker=None,
                          queued_at=now, sent_at=None)
        else:
            values = dict(status=F, finished_at=now, phase="failed", inflight_key=None,
                          error=f"{silent}; gave up after {attempts} attempts")
        session.execute(base.values(revision=Run.revision + 1, updated_at=now, **values))
    session.flush()
    unsent = or_(
        and_(Run.sent_at.is_(None), or_(Run.queued_at <= now - timedelta(seconds=send_grace_s),
                                        Run.phase.startswith("requeued"))),
        Run.sent_at < now - timedelta(seconds=resend_after_s),
    )
    todo = session.execute(select(Run.id, Run.attempts, Run.sent_at).where(Run.status == Q, unsent)).all()
    out = []
    for run_id, attempts, sent_at in todo:
        # Lease the send (sent_at = now, compare-and-set), so that several
        # reapers (API and every worker) do not all send the same run.
        cond = Run.sent_at.is_(None) if sent_at is None else Run.sent_at == sent_at
        leased = session.execute(update(Run).where(Run.id == run_id, Run.status == Q, Run.attempts == attempts, cond)
                                 .values(sent_at=now)).rowcount
        if leased:
            out.append((run_id, attempts))
    session.flush()
    return out


def reap_lost_runs(session: Session, *, stale_after_s: float, max_attempts: int) -> list[tuple[str, int]]:
    """Requeue or fail the runs of dead workers (step 1 of :func:`reap`); returns the requeued ``[(run_id, attempt)]``."""
    before = set(session.scalars(select(Run.id).where(Run.status == Q)))
    todo = reap(session, stale_after_s=stale_after_s, max_attempts=max_attempts, resend_after_s=10**9,
                send_grace_s=10**9)
    return [(rid, a) for rid, a in todo if rid not in before]
