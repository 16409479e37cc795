"""The dashboard: index page, its files under /static, and the vendored Plotly bundle."""

from __future__ import annotations

import importlib.util
import mimetypes
from pathlib import Path

from fastapi import APIRouter, Request
from fastapi.responses import FileResponse, HTMLResponse, PlainTextResponse, Response

router = APIRouter(include_in_schema=False)


def _frontend(request: Request) -> Path:
    return request.app.state.runtime.settings.resolved_frontend_dir()


@router.get("/")
def index(request: Request) -> Response:
    page = _frontend(request) / "index.html"
    if page.is_file():
        return FileResponse(page, media_type="text/html")
    return HTMLResponse("<!doctype html><title>RailCorr</title><p>The dashboard is not installed "
                        f"(no {page.name} in the frontend folder). The API is at <a href='/docs'>/docs</a>.</p>")


@router.get("/static/{path:path}")
def static(request: Request, path: str) -> Response:
    root = _frontend(request).resolve()
    if "\x00" in path or len(path) > 1000:
        return PlainTextResponse("not found", status_code=404)
    try:
        target = (root / path).resolve()
    except (OSError, ValueError):
        return PlainTextResponse("not found", status_code=404)
    if root not in target.parents or not target.is_file():
        return PlainTextResponse("not found", status_code=404)
    media = "text/javascript" if target.suffix in (".js", ".mjs") else (mimetypes.guess_type(target.name)[0] or "application/octet-stream")
    return FileResponse(target, media_type=media)


@router.get("/vendor/plotly.min.js")
def plotly_js() -> Response:
    spec = importlib.util.find_spec("plotly")
    if spec is None or not spec.submodule_search_locations:
        return PlainTextResponse("plotly is not installed", status_code=404)
    path = Path(list(spec.submodule_search_locations)[0]) / "package_data" / "plotly.min.js"
    if not path.is_file():
        return PlainTextResponse("plotly.min.js not found", status_code=404)
    return FileResponse(path, media_type="text/javascript", headers={"Cache-Control": "public, max-age=86400"})
