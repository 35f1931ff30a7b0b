"""The benchmarks still run: each script on its smallest work, against today's library (no figure is judged)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
#: Each benchmark with the least work its options allow (``{tmp}``: a fresh directory), and a line it prints.
SMALLEST = {
    "bench_bundle.py": (
        ["--sizes", "1", "2", "--agents", "mlp", "snn", "--steps", "60", "--roofline"],
        "snn    roofline: products",
    ),
    "bench_env.py": (["--steps", "100"], "step_fast (training path)"),
    "bench_lif.py": (["--steps", "5", "--runs", "1", "--repeats", "1"], "fwd native"),
    "bench_pins.py": (["--repeats", "2", "--rounds", "1", "--agents", "mlp"], "pinned/native"),
    "bench_plan.py": (["--repeats", "1"], "snakemake -n"),
    "bench_train.py": (["--repeats", "1", "--rounds", "1", "--episodes", "1", "--out", "{tmp}"], "train steps/s"),
    "bench_vqc.py": ([], "GFLOP/s"),
    "profile_step.py": (["--num-steps", "2", "--repeats", "1"], "qsnn: update"),
}


def test_every_benchmark_is_listed():
    assert sorted(path.name for path in (ROOT / "benchmarks").glob("*.py")) == sorted(SMALLEST)


@pytest.mark.parametrize("script", sorted(SMALLEST))
def test_the_benchmark_runs_on_its_smallest_work(script, tmp_path):
    arguments, printed = SMALLEST[script]
    command = [sys.executable, str(ROOT / "benchmarks" / script), *(a.format(tmp=tmp_path) for a in arguments)]
    done = subprocess.run(command, cwd=ROOT, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    assert printed in done.stdout
