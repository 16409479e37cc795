"""Run every benchmark in bench/ and merge their figures into bench/results.json.

Each ``bench_*.py`` script is run in its own process (so peak memory is its
own) and writes ``bench/results/<name>.json``; this script only collects them.
Usage: ``./dev bench [NAME ...]`` (names without the ``bench_`` prefix).
"""

from __future__ import annotations

import json
import platform
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def main(argv: list[str]) -> int:
    scripts = sorted(HERE.glob("bench_*.py"))
    if argv:
        scripts = [s for s in scripts if s.stem.removeprefix("bench_") in argv]
    failures = []
    for script in scripts:
        print(f"== {script.name}", flush=True)
        started = time.perf_counter()
        rc = subprocess.call([sys.executable, str(script)], cwd=HERE.parent)
        print(f"   {script.name}: exit {rc} after {time.perf_counter() - started:.1f} s", flush=True)
        if rc:
            failures.append(script.name)
    merged = {
        "machine": {"python": platform.python_version(), "processor": platform.processor(), "cpus": _cpus()},
        "benchmarks": {},
    }
    for path in sorted((HERE / "results").glob("*.json")):
        merged["benchmarks"][path.stem] = json.loads(path.read_text())
    (HERE / "results.json").write_text(json.dumps(merged, indent=2))
    print(f"wrote {HERE / 'results.json'}")
    return 1 if failures else 0


def _cpus() -> int:
    import os

    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
