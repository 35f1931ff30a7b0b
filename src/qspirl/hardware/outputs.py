"""The hardware run's outputs: Parquet, JSON, LaTeX and the trajectory figure, each written atomically."""

from __future__ import annotations

import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.figure import Figure

from ..artefacts import atomic_path, write_atomic, write_json, write_parquet
from ..env.grid import EnvConfig
from ..report.figures import draw_trajectory, save_figure
from ..report.latex import latex_escape
from ..report.tables import METRICS, MISSING, format_mean_se, format_number
from .episode import HardwareRun
from .noisy import NOISY_LABELS, NOISY_METHOD, NoisyEval


def _tt(text: str) -> str:
    """``text`` in typewriter type, LaTeX-escaped."""
    return r"\texttt{" + latex_escape(text) + "}"


def hardware_latex(metrics: Mapping[str, Any]) -> str:
    """The hardware episode's metrics as a booktabs ``tabular`` (a fragment for a ``table`` float)."""
    lines = [
        r"\begin{tabular}{lrrrrrr}",
        r"\toprule",
        r"\textbf{Backend} & \textbf{Shots} & \textbf{SR} & \textbf{SPL} & \textbf{PL (m)} & "
        r"\textbf{TR} & \textbf{Agreement} \\",
        r"\midrule",
    ]
    if metrics["skipped"]:
        lines.append(r"\multicolumn{7}{c}{hardware run skipped (" + _tt("hardware.backend: none") + r")} \\")
    else:
        cells = [
            _tt(metrics["backend"]),
            str(metrics["shots"]),
            format_number(metrics["sr"], 0),
            format_number(metrics["spl"], 4),
            format_number(metrics["pl"], 2),
            format_number(metrics["tr"], 3),
            format_number(metrics["action_agreement"], 3),
        ]
        lines.append(" & ".join(cells) + r" \\")
    lines += [r"\bottomrule", r"\end{tabular}"]
    if not metrics["skipped"]:
        layout = metrics["layout"]
        lines.append(
            f"% seed {metrics['seed']}, outcome {metrics['outcome']} after {metrics['steps']} steps; "
            f"transpiled depth {metrics['transpiled_depth']}, {metrics['two_qubit_gates']} two-qubit gates, "
            f"physical qubits {layout['physical_qubits']}; Agreement: share of steps whose action equals "
            "the exact simulator's"
        )
    return "\n".join(lines) + "\n"


def hardware_figure(env_config: EnvConfig, run: HardwareRun) -> Figure:
    """The hardware episode's trajectory on its layout, or a panel saying the run was skipped."""
    figure = Figure(figsize=(4.2, 4.6), layout="constrained")
    ax = figure.add_subplot()
    if run.metrics["skipped"]:
        ax.text(0.5, 0.5, "hardware run skipped\n(hardware.backend: none)", ha="center", va="center")
        ax.set_axis_off()
        return figure
    draw_trajectory(ax, env_config, run.episode)
    ax.legend(loc="upper left", fontsize=7, framealpha=0.9)
    metrics = run.metrics
    figure.suptitle(f"QSNN on {metrics['backend_name']}, {metrics['shots']} shots per circuit", fontsize=9)
    return figure


def write_outputs(
    run: HardwareRun,
    env_config: EnvConfig,
    meta: Mapping[str, Any],
    episode_path: str | Path,
    metrics_path: str | Path,
    tex_path: str | Path,
    pdf_path: str | Path,
    png_path: str | Path,
) -> None:
    """Write every output of the hardware rule, each atomically, with ``meta`` as provenance."""
    write_parquet(episode_path, run.steps, {**meta, "metrics": run.metrics})
    write_json(metrics_path, {**run.metrics, "provenance": dict(meta)})
    text = hardware_latex(run.metrics)
    write_atomic(tex_path, lambda tmp: tmp.write_text(text))
    save_figure(hardware_figure(env_config, run), pdf_path, png_path)


def noisy_latex(summary: pd.DataFrame) -> str:
    """The noisy evaluation, one row per condition, as a booktabs ``tabular`` (a fragment for a ``table``)."""
    keys = ("sr", "spl", "pl", "tr")
    header = [
        r"\textbf{Condition}",
        r"\textbf{Backend}",
        r"\textbf{Shots}",
        *(METRICS[key][0] for key in keys),
        r"\textbf{Changed}",
    ]
    lines = [r"\begin{tabular}{llrccccr}", r"\toprule", " & ".join(header) + r" \\", r"\midrule"]
    for row in summary.to_dict("records"):
        cells = [
            NOISY_LABELS[row["condition"]],
            _tt(row["backend"]),
            str(row["shots"]) if row["shots"] else MISSING,
            *(format_mean_se(row[key], row[f"{key}_se"], METRICS[key][1], METRICS[key][2]) for key in keys),
            format_number(row["changed_actions"], 3),
        ]
        lines.append(" & ".join(cells) + r" \\")
    lines += [r"\bottomrule", r"\end{tabular}"]
    episodes, circuits = int(summary["n_episodes"].max()), int(summary["n_states"].min())
    lines.append(
        f"% each noisy row: {circuits} circuits (one per state) in batched Estimator jobs, each state's <Z> "
        f"measured once and frozen into a Q-table (one noisy draw per state, not fresh noise at every visit), "
        f"played greedily on {episodes} test seeds; Changed: share of those states whose greedy action "
        "differs from the exact table's"
    )
    return "\n".join(lines) + "\n"


def write_noisy_outputs(
    result: NoisyEval,
    meta: Mapping[str, Any],
    summary_path: str | Path,
    tables_path: str | Path,
    episode_paths: Mapping[str, str | Path],
    tex_path: str | Path,
) -> None:
    """Write the noisy evaluation: summary, tables (.npz), per-condition episodes, LaTeX; ``meta`` as provenance."""
    tables = result.tables
    circuits = {name: noisy.circuit for name, noisy in tables.items() if noisy.circuit}
    common = {**meta, "method": NOISY_METHOD}
    write_parquet(summary_path, result.summary, {**common, "circuits": circuits})
    arrays = {f"{kind}_{name}": getattr(noisy, kind) for name, noisy in tables.items() for kind in ("q", "z", "states")}
    with atomic_path(tables_path) as tmp, open(tmp, "wb") as handle:
        np.savez(handle, rates=result.rates, **arrays, meta=np.array(json.dumps(common, default=str)))
    for name, noisy in tables.items():
        episode_meta = {**common, "condition": name, "backend": noisy.backend, "shots": noisy.shots}
        write_parquet(episode_paths[name], result.episodes[name], episode_meta)
    text = noisy_latex(result.summary)
    write_atomic(tex_path, lambda tmp: tmp.write_text(text))
