"""The FastAPI application: thin routes over :mod:`railcorr_api.service`.

``create_app(settings)`` builds the app; ``app`` (module level, for
``uvicorn railcorr_api.api:app``) reads the settings from the environment.
The contract is ``docs/api-contract.md``.
"""

from __future__ import annotations

import asyncio
import importlib.util
import json
import logging
import mimetypes
import threading
from contextlib import asynccontextmanager
from datetime import datetime, timedelta
from pathlib import Path
from typing import Any, Callable, Iterator

import anyio
from fastapi import Depends, FastAPI, HTTPException, Query, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import FileResponse, HTMLResponse, JSONResponse, PlainTextResponse, Response
from pydantic import ValidationError
from sqlalchemy import select, text
from sqlalchemy.orm import Session
from sse_starlette.sse import EventSourceResponse

from railcorr.schema import format_validation_error, parse_study, study_json_schema

from . import db, export, schemas, service
from .models import FINAL_STATUSES, Run, Study, Sweep, User, utcnow
from .security import user_for_token
from .settings import Settings, get_settings

log = logging.getLogger("railcorr.api")

ERRORS = {
    401: {"model": schemas.MessageBody, "description": "Missing, invalid or revoked token."},
    404: {"model": schemas.MessageBody, "description": "Not found, or it belongs to another team."},
}
INVALID = {422: {"model": schemas.ValidationErrorBody, "description": "Invalid input; each entry names the field and the allowed range."}}


def create_app(settings: Settings | None = None, enqueue: Callable[[str, int], None] | None = None) -> FastAPI:
    """The API for ``settings``; ``enqueue(run_id, attempt)`` sends a run to the workers."""
    settings = settings or get_settings()
    url = settings.effective_database_url
    celery_apps: list[Any] = []

    def celery_app():
        # Built from *these* settings (not the environment's), on first use;
        # sending a message never imports the solver.
        if not celery_apps:
            from railcorr_worker.app import make_app

            celery_apps.append(make_app(settings))
        return celery_apps[0]

    def default_enqueue(run_id: str, attempt: int) -> None:
        from railcorr_worker.app import RUN_TASK

        celery_app().send_task(RUN_TASK, args=[run_id, attempt], queue=settings.queue_name)

    enqueue = enqueue or default_enqueue
    factory = db.session_factory(url)
    halt = threading.Event()

    def reap_loop() -> None:
        while not halt.wait(settings.reap_interval_s):
            try:
                with db.session_scope(url) as s:
                    requeued = service.reap_lost_runs(s, stale_after_s=settings.stale_after_s,
                                                      max_attempts=settings.max_attempts)
                for run_id, attempt in requeued:
                    _send(run_id, attempt)
            except Exception:
                log.exception("reaping lost runs failed")

    @asynccontextmanager
    async def lifespan(_: FastAPI):
        if settings.auto_migrate:
            await anyio.to_thread.run_sync(db.migrate, url)
        thread = None
        if settings.reaper_in_api:
            thread = threading.Thread(target=reap_loop, daemon=True, name="railcorr-api-reaper")
            thread.start()
        yield
        halt.set()

    app = FastAPI(
        title="RailCorr API",
        version=service.solver_version(),
        description=(
            "Short pitch rail corrugation studies: submit FE studies (modal, hammer test, vehicle-track, "
            "constraint comparison, sweeps), follow their progress, and search and export the team's archive. "
            "Authenticate with `Authorization: Bearer TOKEN`; event streams and downloads also take `?token=`. "
            "SI units throughout (speed_kmh excepted); units are in the field names."
        ),
        lifespan=lifespan,
    )
    app.state.settings = settings

    def _send(run_id: str, attempt: int) -> None:
        try:
            enqueue(run_id, attempt)
        except Exception as exc:  # broker down: the run must not wait forever
            log.exception("enqueue of run %s failed", run_id)
            with db.session_scope(url) as s:
                service.mark_enqueue_failed(s, run_id, attempt, str(exc))

    # ------------------------------------------------------------------ deps
    def get_session() -> Iterator[Session]:
        with db.session_scope(url) as session:
            yield session

    # scope="function": the commit happens before the response is sent, so a
    # client's next request always sees its previous change.
    session_dep = Depends(get_session, scope="function")

    def _user(session: Session, token: str | None) -> User:
        user = user_for_token(session, token or "")
        if user is None:
            raise HTTPException(401, "invalid or expired token", headers={"WWW-Authenticate": "Bearer"})
        return user

    def _bearer(request: Request) -> str | None:
        header = request.headers.get("authorization", "")
        scheme, _, value = header.partition(" ")
        return value.strip() if scheme.lower() == "bearer" else None

    def current_user(request: Request, session: Session = session_dep) -> User:
        return _user(session, _bearer(request))

    def current_user_or_query(
        request: Request,
        token: str | None = Query(None, description="API token, for EventSource and download links that cannot set headers."),
        session: Session = session_dep,
    ) -> User:
        return _user(session, _bearer(request) or token)

    # ---------------------------------------------------------------- errors
    @app.exception_handler(service.NotFound)
    async def _not_found(_: Request, exc: service.NotFound):
        return JSONResponse({"detail": f"{exc} not found"}, status_code=404)

    @app.exception_handler(service.Conflict)
    async def _conflict(_: Request, exc: service.Conflict):
        return JSONResponse({"detail": str(exc)}, status_code=409)

    @app.exception_handler(RequestValidationError)
    async def _invalid_request(_: Request, exc: RequestValidationError):
        items = []
        for err in exc.errors():
            loc = [str(p) for p in err.get("loc", ()) if p not in ("body", "query", "path")]
            items.append({"field": ".".join(loc) or "(body)", "message": err.get("msg", "invalid")})
        return JSONResponse({"detail": items}, status_code=422)

    def _invalid(errors: list[dict[str, str]]) -> HTTPException:
        return HTTPException(422, errors)

    def _parse(spec: dict[str, Any]):
        try:
            return parse_study(spec)
        except ValidationError as exc:
            raise _invalid(format_validation_error(exc)) from None
        except ValueError as exc:
            raise _invalid([{"field": "(study)", "message": str(exc)}]) from None

    # ---------------------------------------------------------------- public
    @app.get("/api/health", response_model=schemas.Health, tags=["service"], summary="Database and broker status")
    def health() -> dict[str, Any]:
        database = broker = "ok"
        try:
            with factory() as s:
                s.execute(text("SELECT 1"))
        except Exception as exc:
            database = f"error: {exc}"
        try:
            with celery_app().connection_for_write() as conn:
                conn.ensure_connection(max_retries=1, timeout=2)
        except Exception as exc:
            broker = f"error: {exc}"
        status = "ok" if database == broker == "ok" else "degraded"
        return {"status": status, "database": database, "broker": broker, "solver_version": service.solver_version()}

    @app.get("/api/schema/study", tags=["service"], summary="JSON Schema of a study")
    def schema_study() -> dict[str, Any]:
        return study_json_schema()

    # --------------------------------------------------------------- account
    @app.get("/api/presets", response_model=list[schemas.Preset], tags=["service"], responses=ERRORS,
             summary="Model presets and their defaults")
    def presets(user: User = Depends(current_user)) -> list[dict[str, Any]]:
        from railcorr.cli import PRESETS

        return [{"preset": n, "description": d, "defaults": cls().model_dump(mode="json")} for n, (cls, d) in PRESETS.items()]

    @app.get("/api/me", response_model=schemas.Me, tags=["service"], responses=ERRORS, summary="Who the token is")
    def me(user: User = Depends(current_user)) -> dict[str, str]:
        return {"user": user.name, "team": user.team.name}

    # --------------------------------------------------------------- studies
    @app.post("/api/studies", status_code=201, response_model=schemas.StudyOut, tags=["studies"],
              responses={**ERRORS, **INVALID}, summary="Create a study (a named group of runs)")
    def create_study(body: schemas.StudyCreate, user: User = Depends(current_user),
                     session: Session = session_dep) -> dict[str, Any]:
        study = Study(team_id=user.team_id, name=body.name, description=body.description)
        session.add(study)
        session.flush()
        return service.study_to_dict(session, study)

    @app.get("/api/studies", response_model=list[schemas.StudyOut], tags=["studies"], responses=ERRORS,
             summary="The team's studies, newest first")
    def list_studies(user: User = Depends(current_user), session: Session = session_dep) -> list[dict[str, Any]]:
        rows = session.scalars(select(Study).where(Study.team_id == user.team_id).order_by(Study.created_at.desc()))
        return [service.study_to_dict(session, s) for s in rows]

    @app.get("/api/studies/{study_id}", response_model=schemas.StudyOut, tags=["studies"], responses=ERRORS,
             summary="One study")
    def get_study(study_id: str, user: User = Depends(current_user), session: Session = session_dep):
        study = session.get(Study, study_id)
        if study is None or study.team_id != user.team_id:
            raise service.NotFound(f"study {study_id}")
        return service.study_to_dict(session, study)

    # ------------------------------------------------------------------ runs
    @app.post("/api/runs", status_code=202, response_model=schemas.RunAccepted, tags=["runs"],
              responses={**ERRORS, **INVALID}, summary="Submit a study run")
    def submit_run(body: schemas.RunCreate, user: User = Depends(current_user),
                   session: Session = session_dep) -> dict[str, Any]:
        study = _parse(body.spec)
        if study.kind == "sweep":
            raise _invalid([{"field": "kind", "message": "a sweep is submitted with POST /api/sweeps"}])
        run, needs = service.create_run(session, user.team_id, study, study_id=body.study_id, tags=body.tags,
                                        notes=body.notes, fresh=body.fresh)
        session.commit()
        if needs:
            _send(run.id, run.attempts)
        return {"id": run.id, "status": run.status, "cached": run.cached}

    @app.get("/api/runs", response_model=schemas.RunList, tags=["runs"], responses={**ERRORS, **INVALID},
             summary="Search the team's runs, newest first")
    def list_runs(
        kind: str | None = Query(None, description="Study kind."),
        status: str | None = Query(None, description="Status, or several separated by commas."),
        tag: str | None = Query(None, description="Runs carrying this tag."),
        study_id: str | None = Query(None, description="Runs of this study."),
        sweep_id: str | None = Query(None, description="Runs of this sweep."),
        created_after: datetime | None = Query(None, description="Submitted at or after, ISO 8601."),
        created_before: datetime | None = Query(None, description="Submitted at or before, ISO 8601."),
        param: list[str] | None = Query(None, description="PATH=VALUE on the validated spec, e.g. model.constraint=3 or speed_kmh=140; repeatable (all must match)."),
        q: str | None = Query(None, description="Text contained in the notes or a tag (case-insensitive)."),
        limit: int = Query(50, ge=1, le=500, description="Page size (1 to 500)."),
        offset: int = Query(0, ge=0, description="Runs skipped before the page."),
        user: User = Depends(current_user),
        session: Session = session_dep,
    ) -> dict[str, Any]:
        try:
            rows, total = service.list_runs(
                session, user.team_id, kind=kind, status=status, tag=tag, study_id=study_id, sweep_id=sweep_id,
                created_after=created_after, created_before=created_before, params=param, q=q, limit=limit,
                offset=offset,
            )
        except ValueError as exc:
            raise _invalid([{"field": "param", "message": str(exc)}]) from None
        return {"items": [service.run_to_dict(r) for r in rows], "total": total}

    @app.get("/api/runs/{run_id}", response_model=schemas.RunOut, tags=["runs"], responses=ERRORS, summary="One run")
    def get_run(run_id: str, user: User = Depends(current_user), session: Session = session_dep):
        return service.run_to_dict(service.get_run(session, user.team_id, run_id))

    @app.patch("/api/runs/{run_id}", response_model=schemas.RunOut, tags=["runs"], responses={**ERRORS, **INVALID},
               summary="Replace tags and/or notes")
    def patch_run(run_id: str, body: schemas.RunPatch, user: User = Depends(current_user),
                  session: Session = session_dep):
        return service.run_to_dict(service.patch_run(session, user.team_id, run_id, body.tags, body.notes))

    @app.post("/api/runs/{run_id}/cancel", response_model=schemas.RunOut, tags=["runs"], responses=ERRORS,
              summary="Cancel a queued or running run (a final one is returned unchanged)")
    def cancel_run(run_id: str, user: User = Depends(current_user), session: Session = session_dep):
        run = service.cancel_run(session, user.team_id, run_id)
        return service.run_to_dict(run)

    @app.post("/api/runs/{run_id}/retry", response_model=schemas.RunOut, tags=["runs"],
              responses={**ERRORS, 409: {"model": schemas.MessageBody, "description": "The run is not failed or cancelled."}},
              summary="Queue a failed or cancelled run again (same id, next attempt)")
    def retry_run(run_id: str, user: User = Depends(current_user), session: Session = session_dep):
        run = service.retry_run(session, user.team_id, run_id)
        session.commit()
        _send(run.id, run.attempts)
        return service.run_to_dict(run)

    # --------------------------------------------------------------- results
    @app.get("/api/runs/{run_id}/results", response_model=list[schemas.ResultInfo], tags=["results"],
             responses=ERRORS, summary="Result items of a run")
    def list_results(run_id: str, user: User = Depends(current_user_or_query), session: Session = session_dep):
        run = service.get_run(session, user.team_id, run_id)
        return service.list_results(session, run)

    @app.get(
        "/api/runs/{run_id}/results/{name}", tags=["results"], responses={**ERRORS, **INVALID,
        200: {"description": "json: {name, type, meta, arrays}; csv: text/csv; npy: one .npy (array=NAME, or the only array) "
              "or an .npz of every array; uff: UFF 58 (frf) or UFF 15 + 55 (modes), ASCII.",
              "content": {"application/json": {"schema": schemas.ResultJson.model_json_schema()}}}},
        summary="One result item in a format")
    def get_result(
        run_id: str,
        name: str,
        format: str = Query("json", pattern="^(json|csv|npy|uff)$", description="json, csv, npy or uff."),
        array: str | None = Query(None, description="npy only: the array to download (else every array as .npz)."),
        user: User = Depends(current_user_or_query),
        session: Session = session_dep,
    ) -> Response:
        run = service.get_run(session, user.team_id, run_id)
        if name == service.SUMMARY_ITEM:
            if run.status != "succeeded":
                raise service.NotFound(f"result {name}")
            if format != "json":
                raise _invalid([{"field": "format", "message": "the summary exists as json only"}])
            return JSONResponse(run.summary or {})
        item = service.load_item(session, run, name)
        if format not in export.formats_for(item.type, item.meta, {k: list(v.shape) for k, v in item.arrays.items()}):
            raise _invalid([{"field": "format", "message": f"result {name} of type {item.type} has no {format} form"}])
        base = f"{run.id[:8]}-{name}"
        if format == "json":
            return JSONResponse(export.item_to_json(item))
        if format == "csv":
            return Response(export.item_to_csv(item), media_type="text/csv",
                            headers={"Content-Disposition": f'attachment; filename="{base}.csv"'})
        if format == "npy":
            try:
                data, media, filename = export.item_to_npy(item, array)
            except KeyError:
                raise _invalid([{"field": "array", "message": f"one of {sorted(item.arrays)}"}]) from None
            return Response(data, media_type=media,
                            headers={"Content-Disposition": f'attachment; filename="{run.id[:8]}-{filename}"'})
        return Response(export.item_to_uff(item), media_type="text/plain",
                        headers={"Content-Disposition": f'attachment; filename="{base}.uff"'})

    # ---------------------------------------------------------------- sweeps
    @app.post("/api/sweeps", status_code=202, response_model=schemas.SweepAccepted, tags=["sweeps"],
              responses={**ERRORS, **INVALID}, summary="Submit a sweep: one run per grid point")
    def submit_sweep(body: schemas.SweepCreate, user: User = Depends(current_user),
                     session: Session = session_dep) -> dict[str, Any]:
        study = _parse(body.spec)
        if study.kind != "sweep":
            raise _invalid([{"field": "kind", "message": "must be 'sweep' (single studies go to POST /api/runs)"}])
        sweep, runs = service.create_sweep(session, user.team_id, study, study_id=body.study_id, tags=body.tags)
        session.commit()
        for run, needs in runs:
            if needs:
                _send(run.id, run.attempts)
        return {"id": sweep.id, "run_ids": [r.id for r, _ in runs]}

    @app.get("/api/sweeps", response_model=list[schemas.SweepOut], tags=["sweeps"], responses=ERRORS,
             summary="The team's sweeps, newest first (without points)")
    def list_sweeps(user: User = Depends(current_user), session: Session = session_dep):
        rows = session.scalars(select(Sweep).where(Sweep.team_id == user.team_id).order_by(Sweep.created_at.desc()))
        return [service.sweep_to_dict(session, s, with_points=False) for s in rows]

    @app.get("/api/sweeps/{sweep_id}", response_model=schemas.SweepOut, tags=["sweeps"], responses=ERRORS,
             summary="One sweep with its points and its table of scalar results")
    def get_sweep(sweep_id: str, user: User = Depends(current_user), session: Session = session_dep):
        return service.sweep_to_dict(session, service.get_sweep(session, user.team_id, sweep_id))

    @app.post("/api/sweeps/{sweep_id}/cancel", response_model=schemas.SweepOut, tags=["sweeps"], responses=ERRORS,
              summary="Cancel every unfinished point of a sweep")
    def cancel_sweep(sweep_id: str, user: User = Depends(current_user), session: Session = session_dep):
        sweep = service.cancel_sweep(session, user.team_id, sweep_id)
        return service.sweep_to_dict(session, sweep)

    # ---------------------------------------------------------------- events
    poll_s = 0.5

    def _snapshot(run_id: str) -> dict[str, Any] | None:
        with factory() as s:
            run = s.get(Run, run_id)
            return service.run_to_dict(run) if run is not None else None

    @app.get("/api/runs/{run_id}/events", tags=["events"], responses=ERRORS,
             summary="Server-sent events of one run: 'run' with the run on every change; ends after a final state")
    async def run_events(run_id: str, request: Request, user: User = Depends(current_user_or_query)):
        with factory() as s:
            service.get_run(s, user.team_id, run_id)

        async def stream():
            last = None
            while True:
                snap = await anyio.to_thread.run_sync(_snapshot, run_id)
                if snap is None:
                    return
                if snap["revision"] != last:
                    last = snap["revision"]
                    yield {"event": "run", "data": json.dumps(snap)}
                if snap["status"] in FINAL_STATUSES:
                    return
                if await request.is_disconnected():
                    return
                await asyncio.sleep(poll_s)

        return EventSourceResponse(stream(), ping=15)

    def _changed(team_id: int, since: datetime) -> list[dict[str, Any]]:
        with factory() as s:
            rows = s.scalars(select(Run).where(Run.team_id == team_id, Run.updated_at >= since)
                             .order_by(Run.updated_at)).all()
            return [service.run_to_dict(r) for r in rows]

    @app.get("/api/events", tags=["events"], responses=ERRORS,
             summary="Server-sent events of the team's queue: 'run' with a run whenever one changes")
    async def queue_events(request: Request, user: User = Depends(current_user_or_query)):
        team_id = user.team_id

        async def stream():
            seen: dict[str, int] = {}
            # Look back a little at every poll: commits from other processes can
            # carry an updated_at slightly older than our last poll.
            window = timedelta(seconds=5)
            since = utcnow()
            while not await request.is_disconnected():
                now = utcnow()
                for snap in await anyio.to_thread.run_sync(_changed, team_id, since - window):
                    if seen.get(snap["id"]) != snap["revision"]:
                        seen[snap["id"]] = snap["revision"]
                        yield {"event": "run", "data": json.dumps(snap)}
                since = now
                await asyncio.sleep(poll_s)

        return EventSourceResponse(stream(), ping=15)

    # ------------------------------------------------------------- dashboard
    frontend = settings.resolved_frontend_dir()

    @app.get("/", include_in_schema=False)
    def index() -> Response:
        page = frontend / "index.html"
        if page.is_file():
            return FileResponse(page, media_type="text/html")
        return HTMLResponse("<!doctype html><title>RailCorr</title><p>The dashboard is not installed "
                            f"(no {page.name} in the frontend folder). The API is at <a href='/docs'>/docs</a>.</p>")

    @app.get("/static/{path:path}", include_in_schema=False)
    def static(path: str) -> Response:
        root = frontend.resolve()
        target = (root / path).resolve()
        if root not in target.parents or not target.is_file():
            return PlainTextResponse("not found", status_code=404)
        media = "text/javascript" if target.suffix in (".js", ".mjs") else (mimetypes.guess_type(target.name)[0] or "application/octet-stream")
        return FileResponse(target, media_type=media)

    @app.get("/vendor/plotly.min.js", include_in_schema=False)
    def plotly_js() -> Response:
        spec = importlib.util.find_spec("plotly")
        if spec is None or not spec.submodule_search_locations:
            return PlainTextResponse("plotly is not installed", status_code=404)
        path = Path(list(spec.submodule_search_locations)[0]) / "package_data" / "plotly.min.js"
        if not path.is_file():
            return PlainTextResponse("plotly.min.js not found", status_code=404)
        return FileResponse(path, media_type="text/javascript", headers={"Cache-Control": "public, max-age=86400"})

    return app


def __getattr__(name: str):
    # ``uvicorn railcorr_api.api:app`` builds the app from the environment on first use.
    if name == "app":
        global app
        app = create_app()
        return app
    raise AttributeError(name)
