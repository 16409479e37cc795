"""Bytes a dashboard page transfers, measured in the real Chromium.

    .venv/bin/python tests/e2e/page_bytes.py BASE_URL TOKEN RUN_ID

signs in, opens ``#/runs/RUN_ID``, waits until every result card has been
drawn and the network is idle, and prints one JSON line: the sum of the
encoded body and header sizes of every response (what went over the wire,
after any Content-Encoding), the decoded body sizes, and the five largest
responses. The browser tests use :func:`page_transfer` for the budget of
the hammer page; docs/dashboard.md quotes the numbers.
"""

from __future__ import annotations

import json
import sys

CHROMIUM = "/usr/bin/chromium"


def page_transfer(context, url: str, ready: str, timeout_ms: int = 120_000) -> dict:
    """Open url in a fresh page of context; sizes of every response until ``ready`` (a JS predicate) holds."""
    page = context.new_page()
    responses = []
    page.on("requestfinished", lambda req: responses.append(req))
    page.goto(url)
    page.wait_for_function(ready, timeout=timeout_ms)
    page.wait_for_load_state("networkidle")
    rows = []
    for req in responses:
        sizes = req.sizes()
        resp = req.response()
        decoded = len(resp.body()) if resp is not None and req.method != "HEAD" and "/events" not in req.url else 0
        rows.append({"url": req.url.split("?")[0].rsplit("/", 2)[-2:], "query": req.url.partition("?")[2],
                     "wire": sizes["responseBodySize"] + sizes["responseHeadersSize"], "decoded": decoded})
    page.close()
    rows.sort(key=lambda r: -r["wire"])
    return {"requests": len(rows), "wire_bytes": sum(r["wire"] for r in rows),
            "decoded_bytes": sum(r["decoded"] for r in rows), "largest": rows[:5]}


#: True when the run page shows every result card drawn (plots or tables).
RUN_PAGE_READY = (
    "() => { const cards = [...document.querySelectorAll('section.result')];"
    " return cards.length > 1 && !document.querySelector('.loading') &&"
    " cards.every(c => c.querySelector('.main-svg, table, dl, p.muted, p.error')); }"
)


def main() -> None:
    from playwright.sync_api import sync_playwright

    base, token, run_id = sys.argv[1:4]
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=["--headless", "--no-sandbox", "--disable-gpu"])
        context = browser.new_context(viewport={"width": 1280, "height": 800})
        page = context.new_page()
        # Everything a first visit transfers: the sign-in page, the scripts,
        # then the run page (a fresh context: nothing comes from a cache).
        responses = []
        page.on("requestfinished", lambda req: responses.append(req))
        page.goto(f"{base}/#/runs/{run_id}")
        page.fill("#token", token)
        page.click("form.login button[type=submit]")
        page.wait_for_timeout(500)
        if f"/runs/{run_id}" not in page.url:  # a dashboard that does not return to the page asked for
            page.goto(f"{base}/#/runs/{run_id}")
        page.wait_for_function(RUN_PAGE_READY, timeout=180_000)
        page.wait_for_load_state("networkidle")
        rows = []
        for req in responses:
            sizes = req.sizes()
            rows.append({"url": req.url.split("?")[0], "wire": sizes["responseBodySize"] + sizes["responseHeadersSize"]})
        rows.sort(key=lambda r: -r["wire"])
        print(json.dumps({"requests": len(rows), "wire_bytes": sum(r["wire"] for r in rows), "largest": rows[:6]}))
        browser.close()


if __name__ == "__main__":
    main()
