"""The HPC path on a real scheduler: profiles/slurm against the single-node cluster of cluster.sh.

The profile checks at the top need no cluster and always run. The `slurm` tests are opt-in, as
they take minutes and root: `tests/slurm/cluster.sh up`, then QSPIRL_SLURM_TESTS=1 (.ci/run does
both). They poll Slurm every 5 s instead of the profile's 40 s; everything else is the profile. The smoke
pipeline they check is the session's shared smoke run (tests/pipeline_runs.py), which goes through
the test cluster whenever it is up.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from pipeline_runs import ACCOUNT, PARTITION, SlurmHang, slurm_skip_reason, snakemake_on_slurm
from snakemake.cli import parse_args
from snakemake.profiles import ProfileConfigFileParser

ROOT = Path(__file__).resolve().parents[2]
PROFILE = ROOT / "profiles" / "slurm"
HERE = Path(__file__).resolve().parent
SUBMITTED = re.compile(r"^Job (\S+) has been submitted with SLURM jobid (\d+) \(log: (\S+)\)", re.M)


def read_profile() -> dict:
    """profiles/slurm as Snakemake reads it: option name → value (or list of key=value)."""
    with open(PROFILE / "config.yaml") as stream:
        return ProfileConfigFileParser().parse(stream)


def profile_settings(monkeypatch: pytest.MonkeyPatch, **sbatch: str) -> dict:
    """profiles/slurm read with only the given SBATCH_* variables set."""
    for name in ("SBATCH_ACCOUNT", "SBATCH_PARTITION"):
        monkeypatch.delenv(name, raising=False)
    for name, value in sbatch.items():
        monkeypatch.setenv(f"SBATCH_{name.upper()}", value)
    return read_profile()


def workflow_rules() -> set[str]:
    """Names of the rules under workflow/rules/ (read from the files, without running Snakemake)."""
    return {
        match
        for path in (ROOT / "workflow" / "rules").glob("*.smk")
        for match in re.findall(r"^\s*rule (\w+):", path.read_text(), re.M)
    }


@pytest.mark.parametrize("account, partition", [("proj-7", "short"), ("123456", "input")])
def test_account_and_partition_come_from_sbatch_variables(monkeypatch, account, partition):
    resources = profile_settings(monkeypatch, account=account, partition=partition)["default-resources"]
    # Quoted, so Snakemake evaluates them to these strings (not to a number or a Python name).
    assert f"slurm_account={account!r}" in resources
    assert f"slurm_partition={partition!r}" in resources


def test_unset_sbatch_variables_leave_account_and_partition_to_the_plugin(monkeypatch):
    resources = profile_settings(monkeypatch)["default-resources"]
    assert not [entry for entry in resources if entry.startswith("slurm_")]


def test_profile_polls_squeue_and_retries(monkeypatch):
    settings = profile_settings(monkeypatch)
    assert settings["executor"] == "slurm"
    # sacct, the plugin's default, never answers without slurmdbd and the workflow hangs.
    assert settings["slurm-status-command"] == "squeue"
    assert int(settings["retries"]) >= 1
    assert settings["keep-going"] == "True"


def test_profile_resources_and_groups_name_existing_rules(monkeypatch):
    settings = profile_settings(monkeypatch)
    rules = workflow_rules()
    named = {entry.split(":")[0] for entry in settings["set-resources"]}
    named |= {entry.split("=")[0] for entry in settings["groups"]}
    assert named <= rules, f"not rules of the workflow: {sorted(named - rules)}"
    # A bundle's mem_mb and runtime come from the config's per-agent ones; set-resources would override them.
    assert not [e for e in settings["set-resources"] if re.match(r"train(_\w+)?:(mem_mb|runtime)=", e)]


def test_a_bundle_its_q_tables_and_their_validation_form_one_group(monkeypatch):
    """The bundle rules (generated, so the profile cannot name them) carry group run themselves."""
    groups = dict(entry.split("=") for entry in profile_settings(monkeypatch)["groups"])
    assert groups["run_qtable"] == groups["validate"] == "run"
    assert re.search(r"^\s+group:\s+\"run\"$", (ROOT / "workflow/rules/train.smk").read_text(), re.M)


def test_workflow_profile_keeps_the_cluster_settings(monkeypatch):
    """`--profile profiles/slurm` also loads the workflow profile profiles/default, which wins."""
    monkeypatch.chdir(ROOT)
    slurm = profile_settings(monkeypatch)
    _, args = parse_args(["--profile", str(PROFILE), "--configfile", "config/smoke.yaml"])
    assert (args.retries, args.keep_going) == (int(slurm["retries"]), True), (
        "profiles/default overrides profiles/slurm's retries or keep-going; drop them from "
        "profiles/default (Snakemake's defaults are retries 0, keep-going false anyway)"
    )


@pytest.fixture(scope="module")
def cluster() -> None:
    """Skip unless the Slurm tests are switched on and the test cluster is up."""
    reason = slurm_skip_reason()
    if reason:
        pytest.skip(reason)


def slurm_jobs(output: str) -> dict[str, tuple[str, str, str]]:
    """Slurm job id → (state, account, partition) of every job the run in ``output`` submitted."""
    run = re.search(r"SLURM run ID: (\S+)", output)
    assert run, f"no SLURM run ID in the output:\n{output[-4000:]}"
    listing = subprocess.run(
        ["squeue", "-h", "-t", "all", "--name", run.group(1), "-o", "%i|%T|%a|%P"],
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    rows = [line.split("|") for line in listing.splitlines()]
    return {job: (state, account, partition) for job, state, account, partition in rows}


def attempts_of(output: str, rule: str) -> list[str]:
    """Slurm job ids of the submissions of a rule's (ungrouped) jobs, in order."""
    return [job for _, job, log in SUBMITTED.findall(output) if f"/rule_{rule}/" in log]


@pytest.mark.slurm
def test_jobs_go_through_sbatch_fail_and_resume_after_the_time_limit(cluster, tmp_path):
    shutil.copy(HERE / "mechanics.smk", tmp_path / "Snakefile")
    try:
        run = snakemake_on_slurm(tmp_path, "--profile", str(PROFILE), timeout=600)
    except SlurmHang as hang:
        pytest.fail(str(hang))
    output = run.stdout + run.stderr
    jobs = slurm_jobs(output)
    retries = int(read_profile()["retries"])

    assert run.returncode != 0, "a failed job must make snakemake exit non-zero"
    assert {job for _, job, _ in SUBMITTED.findall(output)} == set(jobs)
    assert {(account, partition) for _, account, partition in jobs.values()} == {(ACCOUNT, PARTITION)}
    assert f"slurm_account={ACCOUNT}" in output and f"slurm_partition={PARTITION}" in output

    chain = [line.split() for line in (tmp_path / "chain" / "c.txt").read_text().splitlines()]
    assert [rule for rule, _ in chain] == ["a", "b", "c"]
    assert len({job for _, job in chain}) == 3
    assert all(jobs[job][0] == "COMPLETED" for _, job in chain)

    failed = attempts_of(output, "fail")
    assert len(failed) == 1 + retries
    assert all(jobs[job][0] == "FAILED" for job in failed)
    assert "Error in rule fail" in output and not (tmp_path / "fail.txt").exists()

    # One line per attempt: its Slurm job id and the checkpointed progress it started from.
    slow = [line.split() for line in (tmp_path / "slow.txt").read_text().splitlines()]
    assert [job for job, _ in slow] == attempts_of(output, "slow")
    assert 2 <= len(slow) <= 1 + retries
    assert [jobs[job][0] for job, _ in slow] == ["TIMEOUT"] * (len(slow) - 1) + ["COMPLETED"]
    progress = [int(start) for _, start in slow]
    assert progress[0] == 0 and progress == sorted(set(progress)), progress


@pytest.mark.slurm
def test_smoke_pipeline_through_slurm(cluster, smoke_run):
    """The session's smoke run (tests/pipeline_runs.py) went through the profile on the test cluster;
    tests/test_workflow.py checks what it wrote."""
    assert smoke_run.slurm, "the test cluster is up but the session's smoke run did not go through it"
    repo, output = smoke_run.root, smoke_run.output

    # Every job outside the login node went through sbatch once and Slurm saw it complete.
    submitted = SUBMITTED.findall(output)
    groups = re.findall(r"^\[.*\] Group job (\w+)", output, re.M)
    singles = re.findall(r"^rule (\w+):", output, re.M)
    members = re.findall(r"^    rule (\w+):", output, re.M)
    local = re.findall(r"^localrule (\w+):", output, re.M)
    finished = re.findall(r"^Finished jobid: \d+ \(Rule: (\w+)\)", output, re.M)
    assert len(submitted) == len(groups) + len(singles) > 0
    assert len(finished) == len(singles) + len(members) + len(local)
    jobs = slurm_jobs(output)
    assert sorted(jobs) == sorted(job for _, job, _ in submitted)
    assert {state for state, _, _ in jobs.values()} == {"COMPLETED"}

    # Every output of the DAG is there and up to date, and so is every benchmark file.
    summary = subprocess.run(
        [sys.executable, "-m", "snakemake", "--configfile", "config/smoke.yaml", "--summary"],
        cwd=repo,
        env=dict(os.environ, PYTHONPATH=str(repo / "src")),
        capture_output=True,
        text=True,
        check=True,
    ).stdout
    rows = [line.split("\t") for line in summary.splitlines()[1:] if line]
    assert rows
    stale = [row[0] for row in rows if row[4] != "ok" or row[5] != "no update"]
    assert not stale, f"outputs missing or out of date: {stale}"
    assert all((repo / row[0]).stat().st_size > 0 for row in rows)
    benchmarks = set(re.findall(r"^\s+benchmark: (\S+)", output, re.M))
    assert benchmarks and all((repo / path).is_file() for path in benchmarks)
