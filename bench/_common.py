"""Shared pieces of the benchmarks in bench/: child processes, machine baseline, load, output.

Every benchmark figure is measured twice over: as an absolute wall time, and
as a *ratio* against a baseline measured in the same run, so that a figure
can be compared across machines and across loaded and idle runs.

* :func:`run_child` runs Python code in its own process (so that its peak
  resident set size, ``ru_maxrss``, is its own) and returns the JSON object
  the child prints on its last line of output.
* :func:`run_study_example` runs one ``examples/*.json`` study in a child and
  returns its wall time, the time spent in each progress phase (seconds,
  summed when a phase repeats, as in a constraint comparison) and its peak RSS
  (MiB).
* :func:`machine_baseline` times a fixed, deterministic reference workload
  built from what the solvers lean on (a sparse LU factorisation and solve of
  a 2D Laplacian of 50,176 unknowns, and a dense 1000 x 1000 matrix product),
  best of 3, in a child process with one BLAS thread. A benchmark figure
  divided by ``baseline_s`` is a *normalised time* (dimensionless): how many
  reference workloads the same machine could have done meanwhile.
* :func:`load_average` records the 1, 5 and 15 minute load averages: other
  processes on the machine slow every figure, the baseline included, so a
  ratio is more stable than an absolute time, but not immune.

All times are wall-clock seconds (``time.perf_counter``), memory in MiB.
"""

from __future__ import annotations

import json
import os
import platform
import subprocess
import sys
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
EXAMPLES = ROOT / "examples"
RESULTS = HERE / "results"


def child_env() -> dict[str, str]:
    """The environment for a child: one BLAS thread and the project's numba cache.

    One BLAS thread because the project parallelises by running studies side
    by side, not inside one (see ./dev); the same setting for every figure
    and the baseline keeps their ratio meaningful.
    """
    env = dict(os.environ)
    for name in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        env.setdefault(name, "1")
    env.setdefault("NUMBA_CACHE_DIR", str(ROOT / ".cache" / "numba"))
    return env


def run_child(code: str, *args: str, timeout_s: float = 1800.0) -> dict[str, Any]:
    """Run ``code`` with ``python -c`` and ``args``; return the JSON dict on its last stdout line.

    On failure the dict is ``{"error": <tail of stderr>}`` (the caller
    decides whether that fails the benchmark).
    """
    try:
        proc = subprocess.run([sys.executable, "-c", code, *args], capture_output=True, text=True,
                              env=child_env(), cwd=ROOT, timeout=timeout_s)
    except subprocess.TimeoutExpired:
        return {"error": f"timed out after {timeout_s} s"}
    if proc.returncode:
        print(proc.stderr, file=sys.stderr)
        return {"error": proc.stderr[-2000:]}
    try:
        return json.loads(proc.stdout.strip().splitlines()[-1])
    except (IndexError, ValueError):
        return {"error": "no JSON on the last line of output: " + proc.stdout[-500:] + proc.stderr[-1500:]}


# Runs one study example. The progress callback notes when each phase starts;
# a phase's time runs until the next phase starts (or the study ends), and a
# phase that comes back (one per constraint of a comparison) is summed.
# ``EXTRA`` is a small expression over ``study``, ``result`` and ``timeline``
# that adds study-specific figures.
_STUDY_CHILD = r"""
import json, resource, sys, time
started = time.perf_counter()
from railcorr.schema import parse_study
from railcorr.studies import run_study
study = parse_study(json.load(open(sys.argv[1])))
phases = []
def progress(fraction, phase):
    if not phases or phases[-1][0] != phase:
        phases.append([phase, time.perf_counter()])
t0 = time.perf_counter()
result = run_study(study, progress=progress)
t1 = time.perf_counter()
timeline = {}
for i, p in enumerate(phases):
    end = phases[i + 1][1] if i + 1 < len(phases) else t1
    timeline[p[0]] = round(timeline.get(p[0], 0.0) + end - p[1], 3)
row = {
    "study_wall_time_s": round(t1 - t0, 3),
    "process_wall_time_s": round(t1 - started, 3),
    "peak_rss_mib": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0, 1),
    "phases_s": timeline,
}
row.update(EXTRA)
print(json.dumps(row))
"""


def run_study_example(name: str, extra: str = "{}") -> dict[str, Any]:
    """Run ``examples/<name>`` in a child; wall time, phases and peak RSS (see the module docstring).

    ``extra``: a Python expression (evaluated in the child, after the study)
    giving a dict of more figures, e.g. ``'{"modes": result.summary["mode_count"]}'``.
    """
    return run_child(_STUDY_CHILD.replace("EXTRA", extra), str(EXAMPLES / name))


# The machine baseline. Sizes: 224 x 224 = 50,176 unknowns, a five-point
# Laplacian (the sparsity of a 2D FE mesh; its LU fill is of the order of the
# paper-track's), and a 1000 x 1000 dense product (2 GFLOP, the kind of work
# of the complex-mode reduction). Deterministic: fixed sizes and seed.
_BASELINE_CHILD = r"""
import json, time
import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla
side = 224
one_d = sp.diags([-np.ones(side - 1), 2.0 * np.ones(side), -np.ones(side - 1)], [-1, 0, 1])
eye = sp.identity(side)
A = (sp.kron(one_d, eye) + sp.kron(eye, one_d)).tocsc()
b = np.random.default_rng(1).standard_normal(A.shape[0])
X = np.random.default_rng(2).standard_normal((1000, 1000))
Y = np.random.default_rng(3).standard_normal((1000, 1000))
def best(fn, repeats=3):
    fn()  # warm-up: page in the libraries, first-touch the buffers
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter(); fn(); times.append(time.perf_counter() - t0)
    return min(times)
def sparse():
    x = spla.splu(A).solve(b)
    assert np.linalg.norm(A @ x - b) < 1e-6 * np.linalg.norm(b)
t_sparse = best(sparse)
t_dense = best(lambda: X @ Y)
print(json.dumps({"unknowns": int(A.shape[0]), "sparse_lu_solve_s": round(t_sparse, 4),
                  "dense_matmul_1000_s": round(t_dense, 4), "baseline_s": round(t_sparse + t_dense, 4)}))
"""


def machine_baseline() -> dict[str, Any]:
    """Time the reference workload (best of 3 per part), in a child with one BLAS thread.

    Returns the parts and ``baseline_s``, their sum (s).
    """
    row = run_child(_BASELINE_CHILD, timeout_s=600)
    row["what"] = ("scipy.sparse splu + solve of a 224 x 224 five-point 2D Laplacian (50,176 unknowns) "
                   "+ numpy 1000 x 1000 dense matmul; best of 3 each, one BLAS thread, in a child process")
    return row


def load_average() -> dict[str, float]:
    """The 1, 5 and 15 minute load averages (runnable processes; the machine has ``cpus()`` cores)."""
    one, five, fifteen = os.getloadavg()
    return {"1min": round(one, 2), "5min": round(five, 2), "15min": round(fifteen, 2)}


def cpus() -> int:
    """CPU cores this process may use."""
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count() or 1


def machine() -> dict[str, Any]:
    """A short description of the machine the figures come from."""
    return {"cpus": cpus(), "python": platform.python_version(), "machine": platform.machine(),
            "blas_threads": child_env()["OPENBLAS_NUM_THREADS"]}


def ratio(numerator: float | None, denominator: float | None, digits: int = 3) -> float | None:
    """``numerator / denominator`` rounded, or None when either is missing or the denominator is 0."""
    if numerator is None or denominator is None or denominator == 0:
        return None
    return round(float(numerator) / float(denominator), digits)


class Report:
    """The JSON a benchmark writes: machine, load before and after, baseline before and after, figures.

    The machine baseline is timed when the report opens and again when it is
    written; figures are normalised by the opening one (``baseline_s``), and
    ``baseline_spread`` (closing / opening) shows how much the machine's
    speed changed during the run (load from other processes): a spread far
    from 1 says the normalised figures are uncertain by about that factor.
    """

    def __init__(self, name: str, goal: str):
        self.name = name
        self.data: dict[str, Any] = {"benchmark": name, "goal": goal, "machine": machine(),
                                     "load_average_before": load_average()}
        self.data["machine_baseline_before"] = machine_baseline()

    @property
    def baseline_s(self) -> float | None:
        """The baseline time used to normalise (s): the opening one until the report is written."""
        return self.data["machine_baseline_before"].get("baseline_s")

    def normalised(self, seconds: float | None, digits: int = 3) -> float | None:
        """A wall time divided by the machine baseline (dimensionless), rounded to ``digits``."""
        return ratio(seconds, self.baseline_s, digits)

    def write(self) -> Path:
        """Time the closing baseline, record the load after, write ``bench/results/<name>.json``."""
        self.data["machine_baseline_after"] = machine_baseline()
        self.data["load_average_after"] = load_average()
        before = self.data["machine_baseline_before"].get("baseline_s")
        after = self.data["machine_baseline_after"].get("baseline_s")
        self.data["baseline_spread"] = ratio(after, before)
        RESULTS.mkdir(exist_ok=True)
        path = RESULTS / f"{self.name}.json"
        path.write_text(json.dumps(self.data, indent=2) + "\n")
        print(f"wrote {path}", flush=True)
        return path
