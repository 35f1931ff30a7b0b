"""The scheduler fix (qspirl.pipeline.scheduler): one re-planning timer at a time, checked on our
function and on Snakemake's own scheduler running a small workflow, with and without the fix."""

import threading

from snakemake.scheduling.job_scheduler import JobScheduler

from qspirl.pipeline import scheduler
from tests.pipeline_runs import snakemake


class FakeScheduler:
    """What the fix touches of a JobScheduler: the semaphore a round waits on."""

    def __init__(self) -> None:
        self._open_jobs = threading.Semaphore(0)


def test_a_second_timer_is_not_armed_while_one_is_pending():
    fake = FakeScheduler()
    before = threading.active_count()
    scheduler.schedule_reevaluation_once(fake, 0.2)
    scheduler.schedule_reevaluation_once(fake, 0.2)
    assert threading.active_count() == before + 1
    assert fake._open_jobs.acquire(timeout=2)
    assert not fake._open_jobs.acquire(timeout=0.4), "two releases: the second timer was armed"


def test_the_round_a_timer_starts_can_arm_the_next():
    fake = FakeScheduler()
    scheduler.schedule_reevaluation_once(fake, 0.05)
    assert fake._open_jobs.acquire(timeout=2)
    scheduler.schedule_reevaluation_once(fake, 0.05)
    assert fake._open_jobs.acquire(timeout=2), "no timer after the first had fired"


def test_the_timer_is_a_daemon_so_exit_does_not_wait_for_it():
    fake = FakeScheduler()
    scheduler.schedule_reevaluation_once(fake, 60)
    timers = [t for t in threading.enumerate() if isinstance(t, threading.Timer) and t.interval == 60]
    assert timers and all(t.daemon for t in timers)
    for timer in timers:
        timer.cancel()


def test_the_fix_replaces_the_locked_snakemakes_method(monkeypatch):
    monkeypatch.setattr(JobScheduler, scheduler.METHOD, getattr(JobScheduler, scheduler.METHOD))
    assert scheduler.keep_one_timer()
    assert getattr(JobScheduler, scheduler.METHOD) is scheduler.schedule_reevaluation_once


def test_a_snakemake_without_the_method_is_left_as_it_is():
    class Other:
        pass

    assert not scheduler.keep_one_timer(Other)
    assert not hasattr(Other, scheduler.METHOD)


#: 30 short jobs on one core while 3 more wait (lowest priority) and, once the short ones are done,
#: a job (highest priority) that writes how many threads Snakemake's process (its shell's parent) has.
WORKFLOW = """
from qspirl.pipeline.scheduler import keep_one_timer

if config.get("fix"):
    keep_one_timer()

rule all:
    input: "threads.txt", expand("late/{i}.txt", i=range(3))

rule short:
    output: "short/{i}.txt"
    shell: "touch {output}"

rule late:
    output: "late/{i}.txt"
    priority: -10
    shell: "touch {output}"

rule count:
    input: expand("short/{i}.txt", i=range(30))
    output: "threads.txt"
    priority: 10
    shell: "awk '/^Threads:/ {{print $2}}' /proc/$PPID/status > {output}"
"""


def snakemake_threads(workdir, fix: bool) -> int:
    """The number of threads of Snakemake's process once 30 jobs have finished with others waiting."""
    workdir.mkdir()
    (workdir / "Snakefile").write_text(WORKFLOW)
    result = snakemake(workdir, "--cores", "1", "--quiet", "--config", f"fix={int(fix)}")
    assert result.returncode == 0, result.stderr[-2000:]
    return int((workdir / "threads.txt").read_text())


def test_timers_pile_up_in_snakemake_and_not_with_the_fix(tmp_path):
    fixed = snakemake_threads(tmp_path / "fixed", fix=True)
    plain = snakemake_threads(tmp_path / "plain", fix=False)
    assert fixed < 10, f"{fixed} threads with the fix"
    assert plain >= fixed + 10, (
        f"Snakemake alone kept {plain} threads, with the fix {fixed}: if it no longer piles up timers, drop the fix"
    )
