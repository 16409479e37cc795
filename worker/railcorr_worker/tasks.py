"""The one task: run a stored study and store its results.

The task is thin: claim the run (``queued`` -> ``running`` for this attempt),
call the solver with a progress callback that writes progress and phase to
the database (at most every ``progress_interval_s``) and a ``should_stop``
that reads the run's cancel flag, then write the results and the final state
in one transaction. A heartbeat thread keeps ``heartbeat_at`` fresh while the
solver computes, so the reaper can tell a long run from a dead worker.
"""

from __future__ import annotations

import importlib
import logging
import os
import signal
import socket
import threading
import time
from typing import Any, Callable

from celery import signals
from celery.exceptions import SoftTimeLimitExceeded
from sqlalchemy import select, update

from railcorr_api import db
from railcorr_api.models import Run, utcnow
from railcorr_api.service import finish_run, reap_lost_runs
from railcorr_api.settings import get_settings

from .app import RUN_TASK, enqueue, get_app

app = get_app()

log = logging.getLogger("railcorr.worker")


def _runner() -> Callable[..., Any]:
    module, _, name = get_settings().study_runner.partition(":")
    return getattr(importlib.import_module(module), name)


def _worker_name() -> str:
    return f"{socket.gethostname()}:{os.getpid()}"


class _RunState:
    """What the callbacks of one attempt share (progress throttle, cancel flag)."""

    def __init__(self, url: str, run_id: str, attempt: int, interval_s: float):
        self.url, self.run_id, self.attempt, self.interval_s = url, run_id, attempt, interval_s
        self.last_write = 0.0
        self.last_check = 0.0
        self.stop = False

    def _ours(self):
        return update(Run).where(Run.id == self.run_id, Run.status == "running", Run.attempts == self.attempt)

    def progress(self, fraction: float, phase: str) -> None:
        now = time.monotonic()
        if now - self.last_write < self.interval_s and fraction < 1.0:
            return
        self.last_write = now
        with db.session_scope(self.url) as s:
            res = s.execute(self._ours().values(
                progress=min(max(float(fraction), 0.0), 1.0), phase=str(phase)[:200], heartbeat_at=utcnow(),
                revision=Run.revision + 1, updated_at=utcnow()))
            if res.rowcount != 1:
                self.stop = True  # reaped or finished elsewhere: stop wasting the worker
            else:
                self.stop = self.stop or bool(s.scalar(select(Run.cancel_requested).where(Run.id == self.run_id)))
            self.last_check = now

    def should_stop(self) -> bool:
        now = time.monotonic()
        if not self.stop and now - self.last_check >= min(self.interval_s, 0.5):
            self.last_check = now
            with db.session_scope(self.url) as s:
                row = s.execute(select(Run.status, Run.attempts, Run.cancel_requested).where(Run.id == self.run_id)).first()
            self.stop = row is None or row.cancel_requested or row.status != "running" or row.attempts != self.attempt
        return self.stop

    def heartbeat(self, halt: threading.Event, every_s: float) -> None:
        while not halt.wait(every_s):
            try:
                with db.session_scope(self.url) as s:
                    s.execute(self._ours().values(heartbeat_at=utcnow()))
            except Exception:  # a database hiccup must not kill the run; the next beat retries
                log.exception("heartbeat of run %s failed", self.run_id)


@app.task(name=RUN_TASK, acks_late=True)
def run_task(run_id: str, attempt: int) -> str:
    """Run attempt ``attempt`` of run ``run_id``; returns the final status (or ``skipped``)."""
    settings = get_settings()
    url = settings.effective_database_url
    now = utcnow()
    with db.session_scope(url) as s:
        claimed = s.execute(
            update(Run).where(Run.id == run_id, Run.status == "queued", Run.attempts == attempt)
            .values(status="running", started_at=now, heartbeat_at=now, worker=_worker_name(),
                    phase="starting", progress=0.0, revision=Run.revision + 1, updated_at=now)
        ).rowcount
        spec = s.scalar(select(Run.spec).where(Run.id == run_id)) if claimed else None
    if not claimed:
        log.info("run %s attempt %s is not queued any more; skipped", run_id, attempt)
        return "skipped"

    from pydantic import ValidationError

    from railcorr.schema import format_validation_error, parse_study

    state = _RunState(url, run_id, attempt, settings.progress_interval_s)
    halt = threading.Event()
    beat = threading.Thread(target=state.heartbeat, args=(halt, settings.heartbeat_interval_s), daemon=True)
    beat.start()
    started = time.perf_counter()
    status, result, error = "failed", None, None
    try:
        from railcorr.studies import StudyCancelled

        try:
            study = parse_study(spec)
            result = _runner()(study, progress=state.progress, should_stop=state.should_stop)
            status = "succeeded"
        except StudyCancelled:
            status = "cancelled"
        except SoftTimeLimitExceeded:
            error = f"the run exceeded its time limit of {settings.run_time_limit_s:g} s"
        except ValidationError as exc:  # the spec was valid when stored; a newer schema may disagree
            error = "invalid study: " + "; ".join(f"{e['field']}: {e['message']}" for e in format_validation_error(exc))
        except Exception as exc:  # noqa: BLE001 - every solver failure ends the run with its reason
            log.exception("run %s failed", run_id)
            error = f"{type(exc).__name__}: {exc}"
    finally:
        halt.set()
    elapsed_s = time.perf_counter() - started
    if result is not None:
        elapsed_s = float(result.summary.get("wall_time_s", elapsed_s))
    with db.session_scope(url) as s:
        if not finish_run(s, run_id, attempt, status=status, result=result, error=error, elapsed_s=elapsed_s):
            log.warning("run %s attempt %s was taken over meanwhile; its results are dropped", run_id, attempt)
            return "superseded"
    return status


# --------------------------------------------------------------------------
# Worker lifecycle: reaper loop, parent watchdog, fresh connections per child
# --------------------------------------------------------------------------
def reap_once() -> int:
    """Requeue or fail the runs of dead workers; returns how many were requeued."""
    settings = get_settings()
    with db.session_scope(settings.effective_database_url) as s:
        requeued = reap_lost_runs(s, stale_after_s=settings.stale_after_s, max_attempts=settings.max_attempts)
    for run_id, attempt in requeued:
        enqueue(run_id, attempt)
    return len(requeued)


def _reaper_loop(halt: threading.Event) -> None:
    interval = get_settings().reap_interval_s
    while not halt.wait(interval):
        try:
            reap_once()
        except Exception:
            log.exception("reaping lost runs failed")


def _parent_watchdog(parent_pid: int) -> None:
    # The embedded server starts this worker; when the server dies by any
    # signal the worker (its whole process group, children included) goes too.
    while True:
        time.sleep(1.0)
        if os.getppid() != parent_pid:
            log.warning("parent %s is gone; worker stops", parent_pid)
            try:
                os.killpg(os.getpgid(0), signal.SIGKILL)
            finally:
                os._exit(1)


_halt = threading.Event()


@signals.worker_ready.connect
def _on_worker_ready(**_: Any) -> None:
    try:
        count = reap_once()
        if count:
            log.warning("requeued %d run(s) left running by a dead worker", count)
    except Exception:
        log.exception("reaping lost runs at start failed")
    threading.Thread(target=_reaper_loop, args=(_halt,), daemon=True, name="railcorr-reaper").start()
    parent = os.environ.get("RAILCORR_PARENT_PID")
    if parent:
        threading.Thread(target=_parent_watchdog, args=(int(parent),), daemon=True).start()


@signals.worker_shutdown.connect
def _on_worker_shutdown(**_: Any) -> None:
    _halt.set()


@signals.worker_process_init.connect
def _on_child_start(**_: Any) -> None:
    # Connections opened by the parent must not be shared with a forked child.
    db.reset_engines()
