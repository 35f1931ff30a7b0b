"""Planning the workflow: ``snakemake -n`` wall time and what importing the planner's modules costs.

Run: python benchmarks/bench_plan.py [--repeats N] [--configfile YAML ...]
Each figure is the median of ``--repeats`` fresh processes. The import of ``qspirl.config`` (what
the Snakefile imports first) is set against the import of ``torch`` measured in the same run, so
the ratio holds on a slower or busier machine; planning should pay well under one torch import.
``snakemake -n --quiet`` runs on the default config and on each ``--configfile`` overlay
(default: config/smoke.yaml), in the repository root, with this interpreter's ``qspirl``.
"""

import argparse
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
#: The modules that the Snakefile and workflow/rules/*.smk import while the DAG is built.
PLANNER_MODULES = (
    "qspirl.config", "qspirl.ablation", "qspirl.document", "qspirl.names", "qspirl.provenance",
    "qspirl.report", "qspirl.select",
)  # fmt: skip
HEAVY = ("torch", "snntorch", "pennylane", "qiskit")


def median_seconds(command: list[str], repeats: int) -> float:
    """Median wall time of ``command`` run ``repeats`` times in the repository root (it must succeed)."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        subprocess.run(command, cwd=ROOT, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def import_seconds(modules: str, repeats: int) -> float:
    """Median time of a fresh interpreter importing ``modules`` (comma-separated), less a bare start."""
    code = f"import {modules}"
    return median_seconds([sys.executable, "-c", code], repeats) - median_seconds([sys.executable, "-c", "pass"], repeats)


def heavy_modules(modules: tuple[str, ...]) -> list[str]:
    """The heavy packages that importing ``modules`` loads."""
    code = (
        f"import sys, {', '.join(modules)}; "
        f"print(' '.join(sorted({{m.split('.')[0] for m in sys.modules}} & set({HEAVY!r}))))"
    )
    out = subprocess.run([sys.executable, "-c", code], cwd=ROOT, check=True, capture_output=True, text=True)
    return out.stdout.split()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--configfile", action="append", help="overlay config (default config/smoke.yaml)")
    args = parser.parse_args()
    overlays = args.configfile or ["config/smoke.yaml"]
    snakemake = str(Path(sys.executable).with_name("snakemake"))
    env_note = os.environ.get("PYTHONPATH", "")
    print(f"planning, median of {args.repeats} fresh processes" + (f" (PYTHONPATH={env_note})" if env_note else ""))
    heavy = heavy_modules(PLANNER_MODULES)
    print(f"  heavy packages the planner's modules import: {', '.join(heavy) or 'none'}")
    torch_s = import_seconds("torch", args.repeats)
    config_s = import_seconds("qspirl.config", args.repeats)
    print(f"  import torch:          {torch_s:6.2f} s")
    print(f"  import qspirl.config:  {config_s:6.2f} s  (ratio to torch {config_s / torch_s:.2f})")
    default_s = median_seconds([snakemake, "-n", "--quiet"], args.repeats)
    print(f"  snakemake -n, default config:    {default_s:6.2f} s  (ratio to import torch {default_s / torch_s:.2f})")
    for overlay in overlays:
        seconds = median_seconds([snakemake, "-n", "--quiet", "--configfile", overlay], args.repeats)
        print(f"  snakemake -n, {overlay + ':':19s}{seconds:6.2f} s  (ratio to import torch {seconds / torch_s:.2f})")


if __name__ == "__main__":
    main()
