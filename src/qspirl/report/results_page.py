"""``docs/results.md``: a pipeline run's results as a Markdown page, written from its own artefacts.

Every number on the page is read from the run's tables (``results/tables``), its hardware records
(``results/hardware``) and the paper's reference data (:mod:`qspirl.report.paper_results`, shown beside ours and
never mixed into them), so the page cannot drift from the artefacts it describes::

    python -m qspirl.report.results_page results docs/results.md --readme README.md   # `make results-page`

The figures the page shows are copied next to it (``figures/``) from ``results/paper``; a second
page's (``--figures figures/search``) links a figure of ``figures/`` whose bytes are the same. With
``--readme`` the headline table (means over training seeds beside the paper's numbers) also replaces
the block between :data:`README_MARKERS` in the README, so that its table is the run's too.
"""

from __future__ import annotations

import argparse
import filecmp
import math
import shutil
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from ..artefacts import parquet_meta, read_json, read_parquet, write_atomic
from ..constants import AGENT_LABELS
from ..errors import ArtefactError
from ..evaluation.metrics import other_protocol
from ..evaluation.selection import hyperparameter_effects, search_outcomes
from ..evaluation.stats import of_seed_protocol
from .paper_comparison import PAPERS_PROTOCOL, versus_paper
from .paper_results import PAPER_HARDWARE, load_paper_results

#: The lines that enclose the README's headline table, which ``--readme`` rewrites.
README_MARKERS: tuple[str, str] = ("<!-- headline:begin -->", "<!-- headline:end -->")
#: Metric → (label, decimals of the mean, decimals of the SE).
FORMATS: dict[str, tuple[str, int, int]] = {
    "sr": ("SR", 2, 3),
    "spl": ("SPL", 3, 3),
    "pl": ("PL (m)", 2, 2),
    "tr": ("TR", 3, 3),
}
#: Labels of the noisy evaluation's conditions.
CONDITIONS: dict[str, str] = {"exact": "exact", "shot_noise": "shot noise", "device_noise": "device noise"}
#: Figures of ``results/paper`` the page shows when the run drew them: file pattern → caption.
FIGURES: dict[str, str] = {
    "training_curves_{env}.png": "{env}×{env} training curves: rolling success rate with each agent's temperature "
    "(dashed, right axis), and the return",
    "trajectories.png": "Test trajectories of the trajectory agent",
    "seed_study.png": "The seed study: each selected configuration's test SR and SPL over its training seeds, "
    "under both greedy protocols",
    "hardware_trajectory_{backend}.png": "The hardware episode on {backend}",
    "noisy_eval_{backend}.png": "The {env0}×{env0} QSNN's Q-table on {backend}: exact, shot noise, device noise",
    "circuit_{backend}.png": "The QSNN's variational circuit as Qiskit draws it",
}


@dataclass(frozen=True)
class RunResults:
    """What one pipeline run wrote that the page reports (the optional parts only when the run made them)."""

    main: pd.DataFrame
    versus: pd.DataFrame
    claims: pd.DataFrame
    comparison: pd.DataFrame
    meta: Mapping[str, Any]
    hardware: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    noisy: Mapping[str, pd.DataFrame] = field(default_factory=dict)
    ledger: pd.DataFrame | None = None
    ledger_meta: Mapping[str, Any] = field(default_factory=dict)
    #: One row per env × agent × protocol × training seed (``seed_metrics.parquet``), when the run made it.
    seeds: pd.DataFrame | None = None
    #: One row per env × agent × protocol: means over seeds and intervals (``seed_summary.parquet``).
    seed_summary: pd.DataFrame | None = None
    #: Every candidate config in the selection rule's order (``ranking.parquet``), when the run searched.
    ranking: pd.DataFrame | None = None


def load_run(results: Path) -> RunResults:
    """Read a run's tables under ``results`` (``results/`` of a finished ``make paper``)."""
    tables = results / "tables"
    main_path = tables / "main_results.parquet"
    if not main_path.exists():
        raise ArtefactError(f"{main_path} is missing: run `make paper` first, then `make results-page`")
    hardware = {path.parent.name: read_json(path) for path in sorted((results / "hardware").glob("*/metrics.json"))}
    noisy = {
        path.stem.removeprefix("noisy_eval_"): read_parquet(path)
        for path in sorted(tables.glob("noisy_eval_*.parquet"))
    }
    ledger_path = tables / "ledger.parquet"
    seeds_path = tables / "seed_metrics.parquet"
    summary_path = tables / "seed_summary.parquet"
    ranking_path = tables / "ranking.parquet"
    return RunResults(
        main=read_parquet(main_path),
        versus=read_parquet(tables / "vs_paper.parquet"),
        claims=read_parquet(tables / "paper_claims.parquet"),
        comparison=read_parquet(tables / "agent_comparison.parquet"),
        meta=parquet_meta(main_path),
        hardware={name: record for name, record in hardware.items() if not record.get("skipped")},
        noisy=noisy,
        ledger=read_parquet(ledger_path) if ledger_path.exists() else None,
        ledger_meta=parquet_meta(ledger_path) if ledger_path.exists() else {},
        seeds=read_parquet(seeds_path) if seeds_path.exists() else None,
        seed_summary=read_parquet(summary_path) if summary_path.exists() else None,
        ranking=read_parquet(ranking_path) if ranking_path.exists() else None,
    )


# ----------------------------------------------------------------------------------------------
# Cells
# ----------------------------------------------------------------------------------------------


def number(value: Any, decimals: int) -> str:
    """``value`` with ``decimals`` decimals; an en dash where it is missing."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return "–"
    return f"{float(value):.{decimals}f}"


def mean_se_cell(row: Mapping[str, Any], metric: str, suffix: str = "") -> str:
    """``mean ± SE`` of ``metric`` (columns ``{metric}{suffix}`` and ``{metric}{suffix}_se``)."""
    _, decimals, se_decimals = FORMATS[metric]
    mean, se = row[f"{metric}{suffix}"], row[f"{metric}{suffix}_se"]
    if se is None or (isinstance(se, float) and math.isnan(se)):
        return number(mean, decimals)
    return f"{number(mean, decimals)} ± {number(se, se_decimals)}"


def interval(low: Any, high: Any, decimals: int) -> str:
    """``[low, high]``, or an en dash when the interval is undefined (one seed)."""
    if any(value is None or (isinstance(value, float) and math.isnan(value)) for value in (low, high)):
        return "–"
    return f"[{number(low, decimals)}, {number(high, decimals)}]"


def mean_interval(mean: Any, low: Any, high: Any, decimals: int) -> str:
    """``mean [low, high]``; the mean alone when the interval is undefined, an en dash without a mean."""
    spread = interval(low, high, decimals)
    return number(mean, decimals) if spread == "–" else f"{number(mean, decimals)} {spread}"


def table(header: Sequence[str], rows: Iterable[Sequence[str]]) -> list[str]:
    """A Markdown table."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    return lines + ["| " + " | ".join(str(cell) for cell in row) + " |" for row in rows]


def agent_label(agent: str, below_threshold: bool = False) -> str:
    """The paper's name of an agent, with † when no candidate reached the validation threshold."""
    return AGENT_LABELS.get(agent, agent) + ("†" if below_threshold else "")


# ----------------------------------------------------------------------------------------------
# Sections
# ----------------------------------------------------------------------------------------------


def cpu_of(meta: dict) -> str:
    """The CPU that made the numbers: its model name, with vendor, family and model where recorded."""
    numerics = meta.get("numerics", {})
    model = numerics.get("cpu_model") or meta.get("platform", "an unrecorded CPU")
    return f"{model} ({numerics['cpu_id']})" if numerics.get("cpu_id") else model


def header(run: RunResults) -> list[str]:
    """Title, what made the numbers, and how to regenerate the page."""
    meta = run.meta
    numerics = meta.get("numerics", {})
    commit = str(meta.get("git_commit") or "unknown")[:7]
    cpu = cpu_of(meta)
    pins = "pinned numerics" if numerics.get("pinned") else "native numerics"
    torch = meta.get("versions", {}).get("torch", "?")
    main_table = run.main
    protocol = str(main_table["protocol"].iloc[0])
    return [
        "# Results",
        "",
        "<!-- Generated by `make results-page` (python -m qspirl.report.results_page) from the artefacts under "
        "results/; do not edit by hand. -->",
        "",
        f"What the pipeline wrote at commit `{commit}`, on {cpu} with torch {torch} and {pins} "
        f"([reproducibility](reproducibility.md)); its main table was written {meta.get('created', '?')}. "
        f"Each selected model plays {int(main_table['n_episodes'].iloc[0])} test layouts; the headline is the "
        f"{protocol} greedy policy ([metrics](metrics.md)); {int(main_table['n_seeds'].max())} training seed(s) per "
        "selected configuration. The paper's numbers stand beside ours (reference data, never mixed into "
        "our tables).",
        "",
    ]


def main_section(run: RunResults) -> list[str]:
    """The main table: ours under both protocols, the paper's beside."""
    paper = load_paper_results().set_index(["env", "agent"])
    protocol = headline_protocol(run)
    other = other_protocol(protocol)
    rows = []
    for row in run.main.to_dict("records"):
        ours = [mean_se_cell(row, metric) for metric in FORMATS]
        side = [mean_se_cell(row, metric, f"_{other}") for metric in ("sr", "spl")]
        key = (int(row["env"]), row["agent"])
        theirs = [number(paper.at[key, m], FORMATS[m][1]) if key in paper.index else "–" for m in FORMATS]
        rows.append(
            [row["env"], agent_label(row["agent"], row["below_threshold"]), f"`{row['config']}`", *ours, *side, *theirs]
        )
    labels = [label for label, _, _ in FORMATS.values()]
    head = ["env", "agent", "config", *labels, f"SR {other}", f"SPL {other}", *(f"paper {label}" for label in labels)]
    return [
        "## The main table",
        "",
        *(["Each row is its configuration's reported run ([selection](selection.md))."] if several_seeds(run) else []),
        f"Test metrics, mean ± SE over the test layouts, {protocol} greedy policy; SR and SPL of the {other} "
        "policy beside; † = no candidate reached the validation threshold, the best was taken "
        "([selection](selection.md)). PL in metres. `results/tables/main_results.parquet`.",
        "",
        *table(head, rows),
        "",
    ]


def agreement(versus: pd.DataFrame) -> str:
    """How many of a comparison's rows agree with the paper, in all and per metric."""
    by_metric = ", ".join(
        f"{FORMATS[metric][0]} {int((group['verdict'] == 'agrees').sum())} of {len(group)}"
        for metric, group in versus.groupby("metric", sort=False)
    )
    return f"{int((versus['verdict'] == 'agrees').sum())} of {len(versus)} ({by_metric})"


def masked_view(main: pd.DataFrame) -> pd.DataFrame:
    """The main table with the masked policy's metrics in its metric columns."""
    columns = {f"{m}_masked{suffix}": f"{m}{suffix}" for m in FORMATS for suffix in ("", "_se")}
    unmasked = [column for column in main.columns if "_unmasked" in column]
    return main.drop(columns=[*unmasked, *columns.values()]).rename(columns=columns)


def versus_section(run: RunResults) -> list[str]:
    """How many metric rows agree with the paper under its protocol (and under the masked one), and
    the ones that differ."""
    versus = run.versus
    verdicts = versus["verdict"].value_counts()
    masked = agreement(versus_paper(masked_view(run.main)))
    differs = versus[versus["verdict"] == "differs"]
    rows = [
        [
            row["env"],
            agent_label(row["agent"]),
            FORMATS[row["metric"]][0],
            number(row["ours"], 3),
            number(row["paper"], 3),
            number(row["z"], 1),
        ]
        for row in differs.to_dict("records")
    ]
    return [
        "## Against the paper",
        "",
        f"Under the paper's greedy policy (the argmax over all five actions), {agreement(versus)} metric rows "
        f"agree with the paper within two combined standard errors; {int(verdicts.get('differs', 0))} differ, "
        f"{int(verdicts.get('undetermined', 0))} cannot be decided (`results/tables/vs_paper.parquet`). The same "
        f"models under the masked policy (the argmax over the valid actions): {masked}. "
        "The rows that differ under the paper's policy:",
        "",
        *table(["env", "agent", "metric", "ours", "paper", "z"], rows),
        "",
    ]


def claims_section(run: RunResults) -> list[str]:
    """The paper's claims, as checked on our numbers."""
    verdict = {True: "holds", False: "fails"}
    rows = [
        [
            row["claim"],
            row["statement"],
            "all" if pd.isna(row["env"]) else row["env"],
            verdict.get(None if pd.isna(row["holds"]) else bool(row["holds"]), "undecided"),
            row["detail"],
        ]
        for row in run.claims.to_dict("records")
    ]
    basis = str(run.claims["basis"].iloc[0])
    return [
        "## The paper's claims",
        "",
        f"Judged on {basis} under the paper's greedy policy (`results/tables/paper_claims.parquet`):",
        "",
        *table(["claim", "statement", "env", "verdict", "detail"], rows),
        "",
    ]


def comparison_section(run: RunResults) -> list[str]:
    """Paired differences in SR between agents over the same test layouts."""
    sr = run.comparison[run.comparison["metric"] == "sr"]
    rows = [
        [
            row["env"],
            f"{agent_label(row['agent_a'])} − {agent_label(row['agent_b'])}",
            number(row["delta"], 2),
            interval(row["episode_low"], row["episode_high"], 2),
            row["test"],
            number(row["p"], 3),
        ]
        for row in sr.to_dict("records")
    ]
    return [
        "## Paired comparisons",
        "",
        "Differences in test SR over the same layouts, with the episode-bootstrap 95% interval and the "
        "paired test's p ([metrics](metrics.md)); `results/tables/agent_comparison.parquet`:",
        "",
        *table(["env", "pair", "ΔSR", "95% interval", "test", "p"], rows),
        "",
    ]


def several_seeds(run: RunResults) -> bool:
    """Whether the run trained more than one seed of each selected configuration."""
    return int(run.main["n_seeds"].max()) >= 2 and run.seeds is not None and run.seed_summary is not None


def seed_cell(row: Mapping[str, Any], metric: str) -> str:
    """A metric's mean over seeds with its 95% interval (a seed-summary row)."""
    return mean_interval(row[f"{metric}_mean"], row[f"{metric}_low"], row[f"{metric}_high"], FORMATS[metric][1])


def within(row: Mapping[str, Any], metric: str, paper_value: Any) -> str:
    """✓ when the paper's value lies in our 95% interval over seeds, ✗ when not, – when undecidable."""
    low, high = row[f"{metric}_low"], row[f"{metric}_high"]
    if pd.isna(paper_value) or pd.isna(low) or pd.isna(high):
        return "–"
    return "✓" if low <= paper_value <= high else "✗"


def summary_rows(run: RunResults, protocol: str) -> dict[tuple[int, str], Mapping[str, Any]]:
    """The seed summary's rows of one protocol, by (env, agent)."""
    chosen = of_seed_protocol(run.seed_summary, protocol, "seed summary")
    return {(int(row["env"]), str(row["agent"])): row for row in chosen.to_dict("records")}


def headline_table(run: RunResults) -> tuple[list[str], str]:
    """The headline table (each selected configuration's means over its training seeds with their 95%
    intervals beside the paper's numbers, under the headline protocol and the other, each seed's SR
    under the headline protocol a column) and a sentence on how many of the paper's numbers lie in our
    intervals."""
    paper = load_paper_results().set_index(["env", "agent"])
    protocol = headline_protocol(run)
    other = other_protocol(protocol)
    summaries = {name: summary_rows(run, name) for name in (protocol, other)}
    seeds = of_seed_protocol(run.seeds, protocol, "per-seed metrics table")
    seed_ids = sorted(int(seed) for seed in seeds["train_seed"].unique())
    per_seed = seeds.set_index(["env", "agent", "train_seed"])["sr"]
    rows, inside = [], {(name, m): 0 for name in (protocol, other) for m in ("sr", "spl")}
    for row in run.main.to_dict("records"):
        key = (int(row["env"]), row["agent"])
        theirs = {m: paper.at[key, m] if key in paper.index else float("nan") for m in ("sr", "spl")}
        cells = []
        for name, m in inside:
            ours = summaries[name][key]
            mark = within(ours, m, theirs[m])
            inside[name, m] += mark == "✓"
            cells += [seed_cell(ours, m), *([number(theirs[m], FORMATS[m][1])] if name == protocol else []), mark]
        runs = [number(per_seed.get((*key, seed)), 2) for seed in seed_ids]
        rows.append([row["env"], agent_label(row["agent"]), row["n_seeds"], *cells, *runs])
    head = [
        "env",
        "agent",
        "seeds",
        "SR",
        "paper SR",
        "in",
        "SPL",
        "paper SPL",
        "in",
        f"SR {other}",
        "in",
        f"SPL {other}",
        "in",
        *(f"SR seed {s}" for s in seed_ids),
    ]
    count = len(rows)
    agreement = (
        f"Under the {protocol} policy the paper's SR lies in {inside[protocol, 'sr']} of {count} intervals, its SPL "
        f"in {inside[protocol, 'spl']} of {count}; the same Q-tables under the {other} policy: SR in "
        f"{inside[other, 'sr']}, SPL in {inside[other, 'spl']}."
    )
    return table(head, rows), agreement


def headline_protocol(run: RunResults) -> str:
    """The protocol of the main table's metric columns."""
    return str(run.main["protocol"].iloc[0])


def policy_name(protocol: str) -> str:
    """'unmasked policy (the paper's)' or 'masked policy'."""
    return f"{protocol} policy" + (" (the paper's)" if protocol == PAPERS_PROTOCOL else "")


def headline_section(run: RunResults) -> list[str]:
    """With several training seeds, the headline: :func:`headline_table` and what it shows."""
    rows, agreement = headline_table(run)
    protocol = headline_protocol(run)
    return [
        "## The headline: means over training seeds",
        "",
        f"Each selected configuration's test SR and SPL ({protocol} greedy policy), mean over its "
        f"{int(run.main['n_seeds'].max())} training seeds with the 95% Student t-interval across seeds, beside the "
        f"paper's single-run numbers, then the same Q-tables played by the {other_protocol(protocol)} policy; *in*: "
        f"✓ where the paper's value lies in our interval. {agreement} The last columns are each seed's SR "
        "(`results/tables/seed_metrics.parquet`, `seed_summary.parquet`).",
        "",
        *rows,
        "",
    ]


def readme_block(run: RunResults) -> list[str]:
    """The README's headline: the table of :func:`headline_table` and the commit and CPU that made it."""
    rows, agreement = headline_table(run)
    commit = str(run.meta.get("git_commit") or "unknown")[:7]
    cpu = cpu_of(run.meta)
    protocol = headline_protocol(run)
    return [
        f"Test SR and SPL, mean over {int(run.main['n_seeds'].max())} training seeds with the 95% t-interval, beside "
        f"the paper's, under the {policy_name(protocol)} and the {policy_name(other_protocol(protocol))}; ✓ where "
        f"the paper's value lies in our interval. {agreement} From `make paper` at commit `{commit}` on {cpu} "
        "([docs/results.md](docs/results.md) has the rest):",
        "",
        *rows,
    ]


def update_readme(readme: Path, run: RunResults) -> Path:
    """Replace the lines between the README's :data:`README_MARKERS` by :func:`readme_block`."""
    begin, end = README_MARKERS
    lines = readme.read_text(encoding="utf-8").splitlines()
    if begin not in lines or end not in lines or lines.index(begin) > lines.index(end):
        raise ArtefactError(f"{readme} has no headline block: put the lines {begin} and {end} where the table goes")
    if not several_seeds(run):
        raise ArtefactError("the README's headline is the means over training seeds; this run trained one seed")
    text = [*lines[: lines.index(begin) + 1], *readme_block(run), *lines[lines.index(end) :]]
    write_atomic(readme, lambda tmp: tmp.write_text("\n".join(text) + "\n", encoding="utf-8"))
    return readme


def one_seed_note(run: RunResults) -> list[str]:
    """With one training seed, what each row of the main table is."""
    if several_seeds(run):
        return []
    return [
        "## Training seeds",
        "",
        "One training seed per selected configuration: each row above is one "
        "draw of training noise. `seeds.train` sets more ([training](training.md)).",
        "",
    ]


def hardware_section(run: RunResults) -> list[str]:
    """The hardware episode of each backend, the paper's beside, and each noisy evaluation."""
    if not run.hardware and not run.noisy:
        return []
    lines = ["## The hardware run", ""]
    rows = [
        [
            f"`{name}`",
            record["shots"],
            record["outcome"],
            record["steps"],
            number(record["spl"], 3),
            number(record["pl"], 2),
            number(record["tr"], 3),
            number(record["action_agreement"], 2),
            record["transpiled_depth"],
            record["two_qubit_gates"],
        ]
        for name, record in run.hardware.items()
    ]
    paper = PAPER_HARDWARE
    rows.append(
        [
            f"paper: `{paper['backend']}`",
            paper["shots"],
            "goal" if paper["success"] else "failure",
            "–",
            number(paper["spl"], 4),
            number(paper["pl"], 2),
            number(paper["tr"], 3),
            "–",
            "–",
            "–",
        ]
    )
    head = ["backend", "shots", "outcome", "steps", "SPL", "PL (m)", "TR", "agreement", "depth", "2-qubit gates"]
    lines += [
        "One greedy test episode of the selected QSNN with its circuit on the backend ([hardware](hardware.md)); "
        "agreement: share of steps whose action equals the exact simulator's. "
        "`results/hardware/<backend>/metrics.json`:",
        "",
        *table(head, rows),
        "",
    ]
    for name, summary in run.noisy.items():
        noisy_rows = [
            [
                CONDITIONS.get(row["condition"], row["condition"]),
                row["shots"] or "–",
                mean_se_cell(row, "sr"),
                mean_se_cell(row, "spl"),
                number(row["changed_actions"], 3),
            ]
            for row in summary.to_dict("records")
        ]
        lines += [
            f"The noisy evaluation on `{name}` (every state's circuit once, frozen into a Q-table, played on "
            f"the test layouts; `results/tables/noisy_eval_{name}.parquet`):",
            "",
            *table(["condition", "shots", "SR", "SPL", "actions changed"], noisy_rows),
            "",
        ]
    return lines


def ledger_section(run: RunResults) -> list[str]:
    """Each switch's effect on test SR and SPL against the default, over seeds."""
    if run.ledger is None:
        return []
    commit = str(run.ledger_meta.get("git_commit") or "unknown")[:7]
    rows = [
        [
            f"`{row['switch']}`",
            f"`{row['value']}`" if row["value"] else "–",
            row["env"],
            agent_label(row["agent"]),
            row["n_seeds"],
            mean_interval(row["sr_mean"], row["sr_low"], row["sr_high"], 3),
            mean_interval(row["delta_sr_mean"], row["delta_sr_low"], row["delta_sr_high"], 3),
            mean_interval(row["delta_spl_mean"], row["delta_spl_low"], row["delta_spl_high"], 3),
        ]
        for row in run.ledger.to_dict("records")
    ]
    return [
        "## The reproduction ledger",
        "",
        "Each switch against the default over the same training seeds, mean and 95% interval "
        f"([ledger](ledger.md)); `results/tables/ledger.parquet`, written at commit `{commit}`:",
        "",
        *table(["switch", "value", "env", "agent", "seeds", "SR", "ΔSR", "ΔSPL"], rows),
        "",
    ]


def figure_names(run: RunResults) -> dict[str, str]:
    """File name → caption of every figure the run can have drawn."""
    envs = sorted({int(env) for env in run.main["env"]})
    backends = sorted({*run.hardware, *run.noisy})
    names: dict[str, str] = {}
    for pattern, caption in FIGURES.items():
        for env in envs if "{env}" in pattern else [None]:
            for backend in backends if "{backend}" in pattern else [None]:
                values = {"env": env, "backend": backend, "env0": envs[0]}
                names[pattern.format(**values)] = caption.format(**values)
    return names


def search_section(run: RunResults) -> list[str]:
    """Each searched env × agent: how many configs reached the threshold, the selected one with its
    test SR and SPL beside the paper's winner's, and where the paper's selected configuration ranks."""
    if run.ranking is None:
        return []
    paper = load_paper_results().set_index(["env", "agent"])
    main = run.main.set_index(["env", "agent"])
    rows = []
    for outcome in search_outcomes(run.ranking):
        key, chosen, theirs = (outcome["env"], outcome["agent"]), outcome["selected"], outcome["paper"]
        rows.append([
            outcome["env"],
            agent_label(outcome["agent"]),
            outcome["configs"],
            outcome["passed"],
            f"`{chosen['config']}`",
            f"{number(chosen['sr'], 2)} / {number(chosen['pl'], 2)}",
            f"{number(main.at[key, 'sr'], 2)} / {number(main.at[key, 'spl'], 3)}" if key in main.index else "–",
            f"{number(paper.at[key, 'sr'], 2)} / {number(paper.at[key, 'spl'], 3)}" if key in paper.index else "–",
            "not searched" if theirs is None
            else f"{int(theirs['rank'])} ({number(theirs['sr'], 2)} / {number(theirs['pl'], 2)})",
        ])  # fmt: skip
    if not rows:
        return []
    head = ["env", "agent", "configs", "SR ≥ threshold", "selected", "its validation SR / PL", "test SR / SPL",
            "paper's test SR / SPL", "paper's configuration: rank (validation SR / PL)"]  # fmt: skip
    return [
        "## The search",
        "",
        "Every candidate configuration ranked by the selection rule on the validation layouts "
        "([selection](selection.md)); the paper's configuration is the one it selected (`config/config.yaml`). "
        "`results/tables/ranking.parquet`:",
        "",
        *table(head, rows),
        "",
        *effects_section(run.ranking),
    ]


def value_text(value: Any) -> str:
    """A hyperparameter's value as the config ids spell it (0.005, not 0.005000)."""
    return f"{value:g}" if isinstance(value, float) else str(value)


def effects_section(ranking: pd.DataFrame) -> list[str]:
    """Each searched env × agent's hyperparameters one value at a time (``selection.hyperparameter_effects``),
    the one the validation SR depends on most first."""
    lines = []
    for (env, agent), effects in hyperparameter_effects(ranking).groupby(["env", "agent"], sort=False):
        rows = [
            [f"`{r.hyperparameter}` = {value_text(r.value)}", r.configs, number(r.sr, 3), r.passed, r.best_rank]
            for r in effects.itertuples()
        ]
        lines += [
            f"{env}×{env} {agent_label(agent)}, each hyperparameter's values over the configurations that have them, "
            "the hyperparameter whose values' mean validation SR differ most first:",
            "",
            *table(["value", "configs", "mean validation SR", "SR ≥ threshold", "best rank"], rows),
            "",
        ]
    return lines


def figures_section(figures: Mapping[str, str], places: Mapping[str, str]) -> list[str]:
    """The figures, each as an image at its place relative to the page (``places``, by file name)."""
    if not figures:
        return []
    lines = ["## Figures", ""]
    for name, caption in figures.items():
        lines += [f"![{caption}]({places[name]}/{name})", ""]
    return lines


def place_figures(source: Path, names: Iterable[str], page_dir: Path, figure_dir: str) -> dict[str, str]:
    """Copy each figure from ``source`` to ``figure_dir`` under ``page_dir``, unless a folder above it
    (``figures`` for ``figures/search``) already holds the same bytes under that name: then the page
    links that one and a stale copy is dropped, so two pages of one docs tree share an equal figure
    instead of keeping it twice. Returns each name's folder, relative to the page."""
    parts = Path(figure_dir).parts
    above = [Path(*parts[:depth]).as_posix() for depth in range(len(parts) - 1, 0, -1)]
    target = page_dir / figure_dir
    places = {}
    for name in names:
        shared = next((folder for folder in above if same_file(source / name, page_dir / folder / name)), None)
        if shared is None:
            target.mkdir(parents=True, exist_ok=True)
            shutil.copyfile(source / name, target / name)
            places[name] = figure_dir
        else:
            (target / name).unlink(missing_ok=True)
            places[name] = shared
    return places


def same_file(figure: Path, other: Path) -> bool:
    """Whether ``other`` is a file with exactly ``figure``'s bytes (:func:`filecmp.cmp`, by content)."""
    return other.is_file() and filecmp.cmp(figure, other, shallow=False)


def results_page(run: RunResults, figures: Mapping[str, str], places: Mapping[str, str]) -> str:
    """The page: header, main table, the paper's numbers and claims, comparisons, seeds, hardware, ledger."""
    sections = [
        header(run),
        *([headline_section(run)] if several_seeds(run) else []),
        main_section(run),
        versus_section(run),
        claims_section(run),
        comparison_section(run),
        one_seed_note(run),
        hardware_section(run),
        search_section(run),
        ledger_section(run),
        figures_section(figures, places),
    ]
    return "\n".join(line for section in sections for line in section).rstrip("\n") + "\n"


def write_results_page(results: Path, out: Path, readme: Path | None = None, figure_dir: str = "figures") -> Path:
    """Write ``out`` from the run under ``results`` and place its figures in ``figure_dir`` beside it
    (another run's page wants its own, as the figures' names are the same; :func:`place_figures`);
    with ``readme``, first its headline block (:func:`update_readme`, which refuses before anything
    is written)."""
    run = load_run(results)
    if readme is not None:
        update_readme(readme, run)
    figures = {name: caption for name, caption in figure_names(run).items() if (results / "paper" / name).exists()}
    places = place_figures(results / "paper", figures, out.parent, figure_dir)
    text = results_page(run, figures, places)
    write_atomic(out, lambda tmp: tmp.write_text(text, encoding="utf-8"))
    return out


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m qspirl.report.results_page RESULTS OUT [--readme README] [--figures DIR]``."""
    parser = argparse.ArgumentParser(prog="python -m qspirl.report.results_page", description=__doc__.splitlines()[0])
    parser.add_argument("results", type=Path, help="a finished run's results/ directory")
    parser.add_argument("out", type=Path, help="the page to write, e.g. docs/results.md")
    parser.add_argument("--readme", type=Path, help="also rewrite this README's headline block, e.g. README.md")
    parser.add_argument(
        "--figures",
        default="figures",
        help="the figures' folder, relative to the page (default figures; e.g. figures/search for a second page)",
    )
    args = parser.parse_args(argv)
    write_results_page(args.results, args.out, args.readme, args.figures)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
