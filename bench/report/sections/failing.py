"""Where something failed: the scenarios and jobs with a collision, a fallback, a false
optimum or no finish, each job with its reproducer file (``bench.report.failures``)."""

from __future__ import annotations

import dataclasses

from .. import failures, tables
from ..document import Details, Heading, Para
from ..writer import Writer


def section(w: Writer) -> None:
    """The failures table and the unfinished jobs, or one line saying none failed."""
    res = w.res
    w.add(Heading(2, "Where something failed"))
    t = failures.scenarios_table(res, w.folder, w.anchors["failures"])
    unfinished = tables.failed_jobs_table(res)
    if t is None:
        if unfinished is None:
            w.add(Para("No job collided, fell back, claimed a false optimum or failed to finish."))
        else:  # only jobs of the plan that never ran
            w.add(Para("No job that ran collided, fell back or claimed a false optimum."))
            w.add(dataclasses.replace(unfinished, anchor=w.anchors["jobs"]))
        return
    per_job = failures.failures_table(res, w.folder)
    w.add(
        t,
        Details(
            f"Every job with a fault, with its reproducer ({len(per_job.rows)} jobs)",
            [per_job],
        )
        if per_job is not None
        else None,
        unfinished,
    )
