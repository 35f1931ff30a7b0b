"""Planning the workflow: ``snakemake -n`` wall time and what importing the planner's modules costs.

Run: python benchmarks/bench_plan.py [--repeats N] [--configfile YAML ...] [--baseline DIR]
Each figure is the median of ``--repeats`` fresh processes. The import of ``qspirl.pipeline.validation`` (what
the Snakefile imports first) and each dry run are set against the import of ``torch`` measured in
the same run, so the ratios hold on a slower or busier machine: planning should cost well under
one torch import more than Snakemake's own start. ``snakemake -n --quiet`` runs on the default
config and on each ``--configfile`` overlay (default: config/smoke.yaml). ``--baseline DIR``
measures another checkout (e.g. ``git worktree add DIR <commit>``) in the same rounds, each round
alternating the two, with ``DIR/src`` as its ``qspirl``; without it, this checkout's ``src``.
Numerics: pinned like every process that imports qspirl, which no figure here depends on (it
times imports and planning, no arithmetic).
"""

import argparse
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
HEAVY = ("torch", "snntorch", "pennylane", "qiskit")
SNAKEMAKE = str(Path(sys.executable).with_name("snakemake"))


def seconds(command: list[str], root: Path) -> float:
    """Wall time of ``command`` in ``root`` with ``root/src`` first on the path (it must succeed)."""
    env = {**os.environ, "PYTHONPATH": str(root / "src")}
    start = time.perf_counter()
    subprocess.run(command, cwd=root, env=env, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - start


def commands(overlays: list[str]) -> dict[str, list[str]]:
    """Label → command of every figure (a bare interpreter start first, to subtract from the imports)."""
    found = {
        "python": [sys.executable, "-c", "pass"],
        "import torch": [sys.executable, "-c", "import torch"],
        "import qspirl.pipeline.validation": [sys.executable, "-c", "import qspirl.pipeline.validation"],
        "snakemake -n, default config": [SNAKEMAKE, "-n", "--quiet"],
    }
    for overlay in overlays:
        found[f"snakemake -n, {overlay}"] = [SNAKEMAKE, "-n", "--quiet", "--configfile", overlay]
    return found


def heavy_modules(root: Path) -> list[str]:
    """The heavy packages that importing ``qspirl.pipeline.validation`` (the planner's library) loads."""
    code = (
        "import sys, qspirl.pipeline.validation; "
        f"print(' '.join(sorted({{m.split('.')[0] for m in sys.modules}} & set({HEAVY!r}))))"
    )
    env = {**os.environ, "PYTHONPATH": str(root / "src")}
    out = subprocess.run([sys.executable, "-c", code], cwd=root, env=env, check=True, capture_output=True, text=True)
    return out.stdout.split()


def figures(medians: dict[str, float]) -> dict[str, float]:
    """The reported figures: imports less a bare interpreter start, dry runs as they are."""
    start = medians["python"]
    return {label: value - start if label.startswith("import") else value
            for label, value in medians.items() if label != "python"}  # fmt: skip


def report(name: str, root: Path, found: dict[str, float]) -> None:
    """Print one checkout's figures and their ratios to ``import torch``."""
    print(f"{name} ({root}): qspirl.pipeline.validation imports {', '.join(heavy_modules(root)) or 'no heavy package'}")
    for label, value in found.items():
        print(f"  {label + ':':38s}{value:7.2f} s  (ratio to import torch {value / found['import torch']:.2f})")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=5)
    parser.add_argument("--configfile", action="append", help="overlay config (default config/smoke.yaml)")
    parser.add_argument("--baseline", type=Path, help="another checkout, measured in the same rounds")
    args = parser.parse_args()
    roots = {"this checkout": ROOT} | ({"baseline": args.baseline.resolve()} if args.baseline else {})
    todo = commands(args.configfile or ["config/smoke.yaml"])
    times: dict[str, dict[str, list[float]]] = {name: {label: [] for label in todo} for name in roots}
    for _ in range(args.repeats):
        for label, command in todo.items():
            for name, root in roots.items():
                times[name][label].append(seconds(command, root))
    print(f"planning, median of {args.repeats} fresh processes per figure")
    found = {name: figures({label: statistics.median(values) for label, values in by_label.items()})
             for name, by_label in times.items()}  # fmt: skip
    for name, root in roots.items():
        report(name, root, found[name])
    if args.baseline:
        print("this checkout / baseline:")
        for label, value in found["this checkout"].items():
            print(f"  {label + ':':38s}{value / found['baseline'][label]:7.2f}")


if __name__ == "__main__":
    main()
