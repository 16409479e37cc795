"""A sweep run locally: every grid point in turn (the service fans them out instead)."""

from __future__ import annotations

from typing import Any

from ..results import ResultItem, StudyResult, scalar_summary
from . import Progress, ShouldStop, check_stop, run_study, scaled


def run(study: Any, progress: Progress, should_stop: ShouldStop) -> StudyResult:
    points = study.points()
    rows = []
    for i, (assignment, point) in enumerate(points):
        check_stop(should_stop)
        sub = run_study(point, scaled(progress, i / len(points), (i + 1) / len(points)), should_stop)
        row = {f"grid.{k}": v for k, v in assignment.items()}
        row.update(scalar_summary(sub.summary))
        rows.append(row)
    table = ResultItem(name="sweep_table", type="table", meta={"rows": rows})
    return StudyResult(summary={"points": rows}, items=[table])
