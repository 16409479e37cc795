"""ASGI middleware of the API: body size limit, NUL guard, security headers, and log redaction.

Pure ASGI (no BaseHTTPMiddleware), so streaming responses (event streams)
pass through untouched and a refused body is never read.
"""

from __future__ import annotations

import json
import logging
import re
from urllib.parse import parse_qsl

#: The dashboard: scripts and modules from this origin only; Plotly sets
#: inline styles (style-src 'unsafe-inline') and its PNG export draws through
#: blob: and data: images. No framing by any site (frame-ancestors 'none').
CSP = ("default-src 'self'; script-src 'self'; style-src 'self' 'unsafe-inline'; img-src 'self' data: blob:; "
       "font-src 'self' data:; connect-src 'self'; worker-src 'self' blob:; object-src 'none'; base-uri 'none'; "
       "form-action 'self'; frame-ancestors 'none'")
#: /docs and /redoc (FastAPI's pages) load their bundle from the jsDelivr CDN and run one inline script.
DOCS_CSP = ("default-src 'self'; script-src 'self' 'unsafe-inline' https://cdn.jsdelivr.net; "
            "style-src 'self' 'unsafe-inline' https://cdn.jsdelivr.net; img-src 'self' data: https://fastapi.tiangolo.com; "
            "connect-src 'self'; worker-src 'self' blob:; object-src 'none'; frame-ancestors 'none'")
DOCS_PATHS = ("/docs", "/redoc", "/docs/oauth2-redirect")


async def _send_json(send, status: int, body: dict) -> None:
    data = json.dumps(body).encode()
    await send({"type": "http.response.start", "status": status,
                "headers": [(b"content-type", b"application/json"), (b"content-length", str(len(data)).encode()),
                            (b"connection", b"close")]})
    await send({"type": "http.response.body", "body": data})


#: Paths that take larger bodies than ``max_body_bytes`` (file uploads), bytes;
#: filled by the routers that need it (routers/measurements.py).
BODY_LIMITS_BY_PATH: dict[str, int] = {}


class GuardMiddleware:
    """Refuses, before any route or authentication runs:

    * a body over ``max_body_bytes`` with 413 (by Content-Length at once, or
      while a chunked body streams in, never reading past the limit);
    * a NUL character in the path or any query value with 422 naming it.

    and adds the security headers to every response.
    """

    def __init__(self, app, max_body_bytes: int):
        self.app = app
        self.limit = int(max_body_bytes)

    async def __call__(self, scope, receive, send):
        if scope["type"] != "http":
            return await self.app(scope, receive, send)
        path = scope.get("path", "")
        limit = BODY_LIMITS_BY_PATH.get(path, self.limit)
        csp = DOCS_CSP if path in DOCS_PATHS else CSP

        async def send_with_headers(message):
            if message["type"] == "http.response.start":
                message.setdefault("headers", [])
                headers = list(message["headers"])
                headers += [(b"content-security-policy", csp.encode()), (b"x-content-type-options", b"nosniff"),
                            (b"x-frame-options", b"DENY"), (b"referrer-policy", b"no-referrer")]
                message["headers"] = headers
            await send(message)

        if "\x00" in path:
            return await _send_json(send_with_headers, 422, {"detail": [
                {"field": "(path)", "message": "the path must not contain a NUL character"}]})
        raw_qs = scope.get("query_string", b"")
        if b"%00" in raw_qs or b"\x00" in raw_qs:
            names = [k for k, v in parse_qsl(raw_qs.decode("latin-1"), keep_blank_values=True)
                     if "\x00" in k or "\x00" in v] or ["(query)"]
            return await _send_json(send_with_headers, 422, {"detail": [
                {"field": n.replace("\x00", "\\0"), "message": "must not contain a NUL character"} for n in names]})

        declared = None
        for key, value in scope.get("headers", []):
            if key == b"content-length":
                declared = value
        if declared is not None:
            try:
                size = int(declared)
            except ValueError:
                size = -1
            if size < 0 or size > limit:
                return await _send_json(send_with_headers, 413, {"detail": f"request body over {limit} bytes"})

        started = False
        refused = False
        received = 0

        async def limited_receive():
            nonlocal received, refused, started
            if refused:
                return {"type": "http.disconnect"}
            message = await receive()
            if message["type"] == "http.request":
                received += len(message.get("body", b""))
                if received > limit:
                    # Answer 413 now and tell the app the client is gone; the
                    # rest of the body is never read.
                    refused = True
                    if not started:
                        started = True
                        await _send_json(send_with_headers, 413, {"detail": f"request body over {limit} bytes"})
                    return {"type": "http.disconnect"}
            return message

        async def tracking_send(message):
            nonlocal started
            if refused:
                return  # the 413 went out; whatever the app answers after it is dropped
            if message["type"] == "http.response.start":
                started = True
            await send_with_headers(message)

        try:
            await self.app(scope, limited_receive, tracking_send)
        except Exception:
            if not refused:
                raise


_SECRET_PARAM = re.compile(r"(?i)\b(token|sig)=[^&\s\"']*")
_BEARER = re.compile(r"(?i)(bearer\s+)[A-Za-z0-9_\-\.]+")
_TOKEN_LIKE = re.compile(r"\brc_[A-Za-z0-9_\-]{20,}")


def redact(text: str) -> str:
    """``text`` with token-like secrets replaced by ``***`` (query tokens, signatures, bearer values)."""
    text = _SECRET_PARAM.sub(lambda m: f"{m.group(1)}=***", text)
    text = _BEARER.sub(lambda m: f"{m.group(1)}***", text)
    return _TOKEN_LIKE.sub("rc_***", text)


class RedactFilter(logging.Filter):
    """Logging filter: no token or link signature reaches a log line (uvicorn's access log included)."""

    def filter(self, record: logging.LogRecord) -> bool:
        try:
            message = record.getMessage()
        except Exception:
            return True
        clean = redact(message)
        if clean != message:
            record.msg, record.args = clean, ()
        return True


def install_log_redaction() -> None:
    """Attach :class:`RedactFilter` to the loggers and handlers that could print a URL or a header."""
    for name in ("uvicorn.access", "uvicorn.error", "uvicorn", "railcorr", "railcorr.api", "fastapi", ""):
        logger = logging.getLogger(name)
        if not any(isinstance(f, RedactFilter) for f in logger.filters):
            logger.addFilter(RedactFilter())
        for handler in logger.handlers:
            if not any(isinstance(f, RedactFilter) for f in handler.filters):
                handler.addFilter(RedactFilter())
