"""Bytes a dashboard page transfers on a first visit, measured in the real Chromium.

    .venv/bin/python tests/e2e/page_bytes.py BASE_URL TOKEN RUN_ID

opens ``#/runs/RUN_ID`` in a fresh browser context (nothing cached), signs
in on the page the dashboard shows, waits until every result card has been
drawn and the network is idle, and prints one JSON line: the sum of the
encoded body and header sizes of every response (what went over the wire,
after any Content-Encoding) and the largest responses. The browser tests use
:func:`page_transfer` for the budget of the hammer page; docs/dashboard.md
quotes the numbers.
"""

from __future__ import annotations

import json
import sys

CHROMIUM = "/usr/bin/chromium"

#: True when the run page shows every result card drawn (plots or tables).
RUN_PAGE_READY = (
    "() => { const cards = [...document.querySelectorAll('section.result')];"
    " return cards.length > 1 && !document.querySelector('.loading') &&"
    " cards.every(c => c.querySelector('.main-svg, table, dl, p.muted, p.error')); }"
)


def page_transfer(browser, base_url: str, token: str, run_id: str, timeout_ms: int = 180_000) -> dict:
    """First visit of a run page by a deep link in a fresh context: sign-in page, scripts, results."""
    context = browser.new_context(viewport={"width": 1280, "height": 800})
    try:
        page = context.new_page()
        finished = []
        page.on("requestfinished", lambda req: finished.append(req))
        page.goto(f"{base_url}/#/runs/{run_id}")
        page.wait_for_selector("#token")
        page.fill("#token", token)
        page.click("form.login button[type=submit]")
        page.wait_for_timeout(300)
        if f"/runs/{run_id}" not in page.url:  # a dashboard that does not return to the page asked for
            page.goto(f"{base_url}/#/runs/{run_id}")
        page.wait_for_function(RUN_PAGE_READY, timeout=timeout_ms)
        page.wait_for_load_state("networkidle")
        rows = []
        for req in finished:
            sizes = req.sizes()
            rows.append({"url": req.url.split("?")[0], "wire": sizes["responseBodySize"] + sizes["responseHeadersSize"]})
    finally:
        context.close()
    rows.sort(key=lambda r: -r["wire"])
    return {"requests": len(rows), "wire_bytes": sum(r["wire"] for r in rows), "largest": rows[:6]}


def main() -> None:
    from playwright.sync_api import sync_playwright

    base, token, run_id = sys.argv[1:4]
    with sync_playwright() as p:
        browser = p.chromium.launch(executable_path=CHROMIUM, args=["--headless", "--no-sandbox", "--disable-gpu"])
        print(json.dumps(page_transfer(browser, base, token, run_id)))
        browser.close()


if __name__ == "__main__":
    main()
