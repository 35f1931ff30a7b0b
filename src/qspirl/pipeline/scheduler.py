"""Snakemake's scheduler with one re-planning timer at a time instead of one more per finished job.

While a job-rate limit is set (always: the CLI's default is ``--max-jobs-per-timespan 100/1s``),
every scheduling round that finds ready jobs arms a ``threading.Timer`` to plan again a timespan
later (``JobScheduler._schedule_reevalutation``, Snakemake 8 and 9), and every finished job starts a
round of its own. So each job that finishes while others wait for a core adds a chain of timers that
lasts the whole run, and Snakemake's own process plans ever more often: after 300 short jobs with 12
long ones waiting on two cores, 106 timer threads kept it at three quarters of a core
(docs/pipeline.md#scheduling). The chains are not daemon threads either, so Snakemake's exit waits
for the last one. Upstream, a workflow of 10,000 jobs ends in ``can't start new thread``
(snakemake/snakemake#3804, open at 9.27.2).

:func:`keep_one_timer` gives the scheduler at most one pending timer, a daemon: the rounds that
jobs' ends trigger stay as they are, and while jobs wait a round still comes at least once a
timespan, which is all the rate limit needs.
"""

from __future__ import annotations

import threading
from typing import Any

from snakemake.scheduling.job_scheduler import JobScheduler

#: The method of Snakemake's JobScheduler that arms the timer (its spelling).
METHOD = "_schedule_reevalutation"
_PENDING = "_qspirl_reevaluation_pending"
_lock = threading.Lock()


def schedule_reevaluation_once(scheduler: Any, delay: float) -> None:
    """Arm one daemon timer that releases ``scheduler._open_jobs`` after ``delay`` seconds, unless
    one is already pending (the flag drops before the release, so the round it starts re-arms)."""
    with _lock:
        if getattr(scheduler, _PENDING, False):
            return
        setattr(scheduler, _PENDING, True)

    def fire() -> None:
        setattr(scheduler, _PENDING, False)
        scheduler._open_jobs.release()

    timer = threading.Timer(delay, fire)
    timer.daemon = True
    timer.start()


def keep_one_timer(scheduler_class: type = JobScheduler) -> bool:
    """Put :func:`schedule_reevaluation_once` in place of the scheduler's own; False, changing
    nothing, where this Snakemake has no such method (a version that plans otherwise)."""
    if not callable(getattr(scheduler_class, METHOD, None)):
        return False
    setattr(scheduler_class, METHOD, schedule_reevaluation_once)
    return True
