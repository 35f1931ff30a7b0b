"""The paper's tables: the main results as a data frame and as LaTeX, and the hyperparameters.

LaTeX output is a fragment (a ``tabular`` and, where needed, its note) for ``\\input`` inside a
``table`` float; it needs the booktabs and multirow packages. Layouts follow the paper: the main
table has one block of rows per environment with SR, SPL, PL and TR as mean ± SE and the best value
of each environment in bold (higher SR and SPL, lower PL and TR; ties all bold, compared as printed);
the hyperparameter table has the search values and the selected values per environment for the
classical and the quantum variant of each family. An agent whose selection missed the validation
threshold carries a dagger and the note says why.

With several training seeds the main table also carries, per env × agent, the mean of each metric
over the selected config's seeds and its 95% t-interval (``qspirl.evaluation.stats.seed_summary``), and its
LaTeX gives each agent a second row with them; :func:`seed_summary_latex` is that summary alone.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import pandas as pd

from ..constants import AGENT_LABELS, AGENTS, PROTOCOLS
from ..errors import ArtefactError
from ..evaluation import metrics
from ..evaluation.metrics import of_protocol
from ..evaluation.selection import search_outcomes
from .latex import latex_escape

#: Columns from the seed summary: training seeds, and per metric the mean over them and its interval.
SEED_COLUMNS: tuple[str, ...] = (
    "n_seeds",
    "sr_seed_mean",
    "sr_seed_low",
    "sr_seed_high",
    "spl_seed_mean",
    "spl_seed_low",
    "spl_seed_high",
    "pl_seed_mean",
    "pl_seed_low",
    "pl_seed_high",
    "tr_seed_mean",
    "tr_seed_low",
    "tr_seed_high",
)
#: The reported run's metrics under each greedy protocol (``{metric}_{protocol}`` and its ``_se``).
PROTOCOL_COLUMNS: tuple[str, ...] = tuple(
    f"{metric}_{protocol}{suffix}"
    for protocol in PROTOCOLS
    for metric in ("sr", "spl", "pl", "tr")
    for suffix in ("", "_se")
)
#: Columns of ``results/tables/main_results.parquet``, in order: the reported run under the headline
#: protocol (``protocol``), then under each protocol, then its seeds.
MAIN_COLUMNS: tuple[str, ...] = (
    "env",
    "agent",
    *metrics.SUMMARY_KEYS,
    "config",
    "seed",
    "below_threshold",
    "protocol",
    *PROTOCOL_COLUMNS,
    *SEED_COLUMNS,
)
#: Metric column → (header, decimals of the mean, decimals of the SE, higher is better).
METRICS: dict[str, tuple[str, int, int, bool]] = {
    "sr": (r"\textbf{SR $\uparrow$}", 3, 4, True),
    "spl": (r"\textbf{SPL $\uparrow$}", 4, 4, True),
    "pl": (r"\textbf{PL (m) $\downarrow$}", 4, 4, False),
    "tr": (r"\textbf{TR $\downarrow$}", 4, 4, False),
}
#: The metrics the main table also shows under the other greedy protocol.
SIDE_METRICS: tuple[str, ...] = ("sr", "spl")
#: Hyperparameter families of the hyperparameter table: group label, classical agent, quantum agent.
FAMILIES: tuple[tuple[str, str, str], ...] = (("SNN", "snn", "qsnn"), ("MLP", "mlp", "qmlp"))
#: Row order and LaTeX label of known hyperparameters.
HPARAM_LABELS: dict[str, str] = {
    "f_max": r"$f_{\max}$ (Hz)",
    "num_steps": r"$T$",
    "dt": r"$\Delta t$",
    "tau_mem": r"$\tau_{\mathrm{mem}}$",
    "tau_syn": r"$\tau_{\mathrm{syn}}$",
    "activation": "Activation",
}
ACTIVATION_LABELS: dict[str, str] = {"relu": "ReLU", "tanh": "Tanh", "sigmoid": "Sigmoid"}
DAGGER: str = r"$^\dagger$"
MISSING: str = "--"
SEED_NOTE: str = (
    "Second row of each model: the mean over the training seeds of its selected configuration, with "
    "its 95\\% t-interval across seeds; first row: the reported run (the first seed), mean $\\pm$ SE "
    "over the test episodes."
)
#: What each greedy protocol plays, for the tables' notes.
PROTOCOL_WORDS: dict[str, str] = {
    "unmasked": "the argmax over all five actions, the paper's policy",
    "masked": "the argmax over the valid actions only",
}
SUMMARY_NOTE: str = (
    "Mean over the training seeds of each selected configuration and its 95\\% t-interval across seeds "
    "(none for one seed); PL and TR average over the seeds with a successful episode ($n$ when fewer)."
)


# ----------------------------------------------------------------------------------------------
# The main results as data
# ----------------------------------------------------------------------------------------------


def results_row(
    env: int, agent: str, episodes: pd.DataFrame, selection: Mapping[str, Any], protocol: str = "unmasked"
) -> dict[str, Any]:
    """One row of the main table: test metrics of an env × agent under ``protocol`` and under each
    protocol (``episodes`` holds both), and how its model was selected."""
    both = {name: metrics.summarize(of_protocol(episodes, name)) for name in PROTOCOLS}
    return {
        "env": int(env),
        "agent": agent,
        **{key: both[protocol][key] for key in metrics.SUMMARY_KEYS},
        "config": str(selection["config"]),
        "seed": int(selection["seed"]),
        "below_threshold": bool(selection["below_threshold"]),
        "protocol": protocol,
        **{
            f"{m}_{name}{suffix}": both[name][f"{m}{suffix}"]
            for name in PROTOCOLS
            for m in ("sr", "spl", "pl", "tr")
            for suffix in ("", "_se")
        },
    }


def seed_columns(row: Mapping[str, Any], seeds: pd.DataFrame | None) -> dict[str, Any]:
    """The seed columns of one main-table row from the seed summary; without one, its run is its only seed."""
    if seeds is None:
        return {
            "n_seeds": 1,
            **{
                f"{m}_seed_{part}": row[m] if part == "mean" else math.nan
                for m in METRICS
                for part in ("mean", "low", "high")
            },
        }
    match = seeds[(seeds["env"] == row["env"]) & (seeds["agent"] == row["agent"])]
    if match.empty:
        raise ArtefactError(
            f"the seed summary has no row for env {row['env']}, agent {row['agent']}; rerun the seed_summary rule"
        )
    if len(match) > 1:
        raise ArtefactError(
            f"the seed summary has {len(match)} rows for env {row['env']}, agent {row['agent']}; pass one protocol's "
            "rows (qspirl.evaluation.stats.of_seed_protocol)"
        )
    found = match.iloc[0]
    return {
        "n_seeds": int(found["n_seeds"]),
        **{f"{m}_seed_{part}": float(found[f"{m}_{part}"]) for m in METRICS for part in ("mean", "low", "high")},
    }


def results_table(
    episodes: Mapping[tuple[int, str], pd.DataFrame],
    selections: Mapping[tuple[int, str], Mapping[str, Any]],
    seeds: pd.DataFrame | None = None,
    protocol: str = "unmasked",
) -> pd.DataFrame:
    """The main results: one row per env × agent, envs ascending, agents in the paper's order.

    ``seeds`` is the seed summary (``qspirl.evaluation.stats.seed_summary``) the seed columns come from, its
    rows of ``protocol`` (``stats.of_seed_protocol``); ``protocol`` the headline protocol of the metric columns.
    """
    keys = sorted(episodes, key=lambda key: (int(key[0]), AGENTS.index(key[1])))
    rows = [results_row(env, agent, episodes[(env, agent)], selections[(env, agent)], protocol) for env, agent in keys]
    rows = [{**row, **seed_columns(row, seeds)} for row in rows]
    return pd.DataFrame(rows, columns=list(MAIN_COLUMNS))


# ----------------------------------------------------------------------------------------------
# Formatting
# ----------------------------------------------------------------------------------------------


def format_number(value: float | None, decimals: int) -> str:
    """Fixed decimals, or '--' for a value that does not exist (no successful episode, one episode)."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return MISSING
    return f"{value:.{decimals}f}"


def format_mean_se(mean: float | None, se: float | None, decimals: int, se_decimals: int) -> str:
    """'0.960 $\\pm$ 0.0197', as the paper prints a mean and its standard error."""
    if format_number(mean, decimals) == MISSING:
        return MISSING
    return f"{format_number(mean, decimals)} $\\pm$ {format_number(se, se_decimals)}"


def format_interval(mean: float | None, low: float | None, high: float | None, decimals: int) -> str:
    """'0.952 [0.931, 0.973]': a mean over training seeds and its interval; the mean alone without one."""
    text = format_number(mean, decimals)
    if text == MISSING or format_number(low, decimals) == MISSING:
        return text
    return f"{text} [{format_number(low, decimals)}, {format_number(high, decimals)}]"


def env_label(env: int) -> str:
    """'20$\\times$20'."""
    return f"{int(env)}$\\times${int(env)}"


def _best(values: Sequence[str], higher: bool) -> set[str]:
    """The best printed values of one column (ties are all best); missing values never are."""
    numbers = {text: float(text) for text in values if text != MISSING}
    if not numbers:
        return set()
    target = (max if higher else min)(numbers.values())
    return {text for text, number in numbers.items() if number == target}


def _note(threshold: float | None) -> str:
    """The dagger's explanation."""
    level = f" (SR $\\geq$ {threshold:g})" if threshold is not None else ""
    return (
        f"{DAGGER}\\,No candidate reached the validation threshold{level}; the candidate with the "
        "highest validation success rate was selected."
    )


# ----------------------------------------------------------------------------------------------
# LaTeX
# ----------------------------------------------------------------------------------------------


def protocol_note(other: str) -> str:
    """What the main table's two last columns are."""
    headline = metrics.other_protocol(other)
    return (
        f"Metrics under the {headline} greedy protocol ({PROTOCOL_WORDS[headline]}); the last two columns: the "
        f"same Q-tables under the {other} protocol ({PROTOCOL_WORDS[other]})."
    )


def _multi_seed(table: pd.DataFrame) -> bool:
    """Whether any row of a main table averages several training seeds."""
    return "n_seeds" in table.columns and bool((table["n_seeds"].fillna(1) > 1).any())


def _seed_row(row: Mapping[str, Any], extra: int = 0) -> str:
    """The second row of an agent in a multi-seed main table: means over seeds and their intervals
    (``extra`` empty cells under the other protocol's columns)."""
    cells = [
        format_interval(row[f"{m}_seed_mean"], row[f"{m}_seed_low"], row[f"{m}_seed_high"], spec[1])
        for m, spec in METRICS.items()
    ]
    label = f"over {int(row['n_seeds'])} seeds"
    return " & ".join(["", *(f"{{\\footnotesize {text}}}" for text in [label, *cells]), *[""] * extra]) + r" \\"


def other_protocol(table: pd.DataFrame) -> str | None:
    """The protocol beside a main table's headline one, when the table holds its SR and SPL (else None)."""
    if "protocol" not in table.columns or table["protocol"].isna().all():
        return None
    (headline,) = set(table["protocol"])
    return metrics.other_protocol(headline)


def side_headers(other: str) -> list[str]:
    """The headers of the other protocol's SR and SPL columns: 'SR (masked) $\\uparrow$'."""
    return [METRICS[key][0].replace(r"$\uparrow$", f"({other}) $\\uparrow$") for key in SIDE_METRICS]


def main_results_latex(table: pd.DataFrame, threshold: float | None = None) -> str:
    """The main results table in the paper's layout (booktabs, one multirow block per environment), with
    the other greedy protocol's SR and SPL in two more columns when the table holds them."""
    other = other_protocol(table)
    side = [] if other is None else [(f"{key}_{other}", key) for key in SIDE_METRICS]
    headers = [spec[0] for spec in METRICS.values()] + (side_headers(other) if side else [])
    header = " & ".join([r"\textbf{Environment}", r"\textbf{Model}", *headers])
    lines = [rf"\begin{{tabular}}{{ll{'c' * len(headers)}}}", r"\toprule", header + r" \\", r"\midrule"]
    multi = _multi_seed(table)
    envs = sorted(table["env"].unique())
    for index, env in enumerate(envs):
        block = table[table["env"] == env]
        cells = {
            key: [format_mean_se(row[key], row[f"{key}_se"], spec[1], spec[2]) for _, row in block.iterrows()]
            for key, spec in METRICS.items()
        }
        best = {
            key: _best([format_number(row[key], METRICS[key][1]) for _, row in block.iterrows()], METRICS[key][3])
            for key in METRICS
        }
        lines.append(f"\\multirow{{{len(block) * (2 if multi else 1)}}}{{*}}{{{env_label(env)}}}")
        for position, (_, row) in enumerate(block.iterrows()):
            label = AGENT_LABELS[row["agent"]] + (DAGGER if row["below_threshold"] else "")
            values = []
            for key in METRICS:
                text = cells[key][position]
                bold = format_number(row[key], METRICS[key][1]) in best[key]
                values.append(f"\\textbf{{{text}}}" if bold else text)
            for column, key in side:
                values.append(format_mean_se(row[column], row[f"{column}_se"], METRICS[key][1], METRICS[key][2]))
            lines.append(f"& {label} & " + " & ".join(values) + r" \\")
            if multi:
                lines.append(_seed_row(row, len(side)))
        if index < len(envs) - 1:
            lines.append(r"\midrule")
    lines += [r"\bottomrule", r"\end{tabular}"]
    notes = ([SEED_NOTE] if multi else []) + ([_note(threshold)] if table["below_threshold"].any() else [])
    notes += [protocol_note(other)] if other is not None else []
    if notes:
        lines += [r"\par\smallskip", f"{{\\footnotesize {' '.join(notes)}\\par}}"]
    return "\n".join(lines) + "\n"


def seed_summary_latex(summary: pd.DataFrame, protocol: str = "unmasked", other: pd.DataFrame | None = None) -> str:
    """The seed summary (:func:`qspirl.evaluation.stats.seed_summary`) of one protocol's rows
    (``stats.of_seed_protocol``) as booktabs: mean [95% interval] over seeds; the note names ``protocol``.
    With ``other``, the other protocol's rows, its SR and SPL stand in two more columns."""
    other_name = metrics.other_protocol(protocol)
    side = {} if other is None else {(int(row["env"]), row["agent"]): row for row in other.to_dict("records")}
    headers = [spec[0] for spec in METRICS.values()] + (side_headers(other_name) if side else [])
    header = " & ".join([r"\textbf{Environment}", r"\textbf{Model}", r"\textbf{Seeds}", *headers])
    lines = [rf"\begin{{tabular}}{{llr{'c' * len(headers)}}}", r"\toprule", header + r" \\", r"\midrule"]
    envs = sorted(summary["env"].unique())
    for index, env in enumerate(envs):
        block = summary[summary["env"] == env]
        lines.append(f"\\multirow{{{len(block)}}}{{*}}{{{env_label(env)}}}")
        for _, row in block.iterrows():
            cells = [_summary_cell(row, metric, spec[1]) for metric, spec in METRICS.items()]
            if side:
                beside = side.get((int(row["env"]), row["agent"]))
                if beside is None:
                    raise ArtefactError(
                        f"the seed summary has no {other_name} row for env {row['env']}, agent {row['agent']}; "
                        "rerun the seed_summary rule"
                    )
                cells += [_summary_cell(beside, key, METRICS[key][1]) for key in SIDE_METRICS]
            label = AGENT_LABELS.get(row["agent"], row["agent"])
            lines.append(f"& {label} & {int(row['n_seeds'])} & " + " & ".join(cells) + r" \\")
        if index < len(envs) - 1:
            lines.append(r"\midrule")
    note = f"{SUMMARY_NOTE} The {protocol} greedy protocol ({PROTOCOL_WORDS[protocol]})"
    note += f"; the last two columns: the same Q-tables under the {other_name} one." if side else "."
    lines += [r"\bottomrule", r"\end{tabular}", r"\par\smallskip", f"{{\\footnotesize {note}\\par}}"]
    return "\n".join(lines) + "\n"


def _summary_cell(row: Mapping[str, Any], metric: str, decimals: int) -> str:
    """One seed-summary cell, with the number of seeds where the metric is defined when fewer than all."""
    text = format_interval(row[f"{metric}_mean"], row[f"{metric}_low"], row[f"{metric}_high"], decimals)
    defined = int(row[f"{metric}_n"])
    return text if defined == int(row["n_seeds"]) or text == MISSING else f"{text} ($n={defined}$)"


def format_hparam(value: Any, search: bool = False) -> str:
    """A hyperparameter value as the paper prints it: ReLU, 100, 0.20 (selected) or 0.2 (search set)."""
    if isinstance(value, str):
        return ACTIVATION_LABELS.get(value, latex_escape(value))
    if isinstance(value, bool):
        return str(value)
    if float(value).is_integer():
        return str(int(value))
    if not search and round(value, 2) == value:
        return f"{value:.2f}"
    return f"{value:g}"


def _search_cell(values: Sequence[Any]) -> str:
    """'$\\{20,100,200\\}$' or '$\\{\\mathrm{ReLU},\\mathrm{Tanh}\\}$'."""
    parts = [f"\\mathrm{{{format_hparam(v, True)}}}" if isinstance(v, str) else format_hparam(v, True) for v in values]
    return "$\\{" + ",".join(parts) + "\\}$"


def _rows_of(names: Sequence[str]) -> list[str]:
    """Known hyperparameters in the paper's order, then any others alphabetically."""
    known = [name for name in HPARAM_LABELS if name in names]
    return known + sorted(set(names) - set(known))


def hyperparams_latex(
    envs: Sequence[int],
    search: Mapping[str, Mapping[str, Sequence[Any]]],
    selections: Mapping[tuple[int, str], Mapping[str, Any]],
    threshold: float | None = None,
) -> str:
    """The hyperparameter table in the paper's layout.

    ``search`` maps a family's group label ('SNN', 'MLP') to its searched values per hyperparameter
    (classical and quantum together); ``selections`` maps (env, agent) to its selection record
    (``hparams``, ``below_threshold``). A family without any configured agent is left out.
    """
    envs = [int(env) for env in envs]
    n = len(envs)
    columns = "llc|" + "c" * n + "|" + "c" * n
    env_headers = " & ".join(env_label(env) for env in envs)
    lines = [
        f"\\begin{{tabular}}{{{columns}}}",
        r"\toprule",
        f" & & \\textbf{{Search Values}} & \\multicolumn{{{n}}}{{c|}}{{\\textbf{{Classical}}}} "
        f"& \\multicolumn{{{n}}}{{c}}{{\\textbf{{Quantum}}}} \\\\",
        f"\\cmidrule(lr){{4-{3 + n}}} \\cmidrule(lr){{{4 + n}-{3 + 2 * n}}}",
        f"\\textbf{{Group}} & \\textbf{{Hyperparameter}} & & {env_headers} & {env_headers} \\\\",
    ]
    marked = False
    for group, classical, quantum in FAMILIES:
        space = search.get(group) or {}
        names = _rows_of(list(space))
        if not names:
            continue
        lines.append(r"\midrule")
        for position, name in enumerate(names):
            lead = f"\\multirow{{{len(names)}}}{{*}}{{\\textbf{{{group}}}}}" if position == 0 else ""
            cells = []
            for agent in (classical, quantum):
                for env in envs:
                    record = selections.get((env, agent))
                    if record is None or name not in record["hparams"]:
                        cells.append(MISSING)
                        continue
                    below = bool(record["below_threshold"])
                    marked |= below
                    cells.append(format_hparam(record["hparams"][name]) + (DAGGER if below else ""))
            label = HPARAM_LABELS.get(name, f"\\texttt{{{name.replace('_', chr(92) + '_')}}}")
            lines.append(f"{lead} & {label} & {_search_cell(space[name])} & " + " & ".join(cells) + r" \\")
    lines += [r"\bottomrule", r"\end{tabular}"]
    if marked:
        lines += [r"\par\smallskip", f"{{\\footnotesize {_note(threshold)}\\par}}"]
    return "\n".join(lines) + "\n"


def ranking_latex(ranking: pd.DataFrame) -> str:
    """The search's outcome per searched env × agent (``ranking.parquet``, more than one candidate): how
    many configs reached the threshold, the selected config's validation SR and PL, and the rank and
    validation SR and PL of the paper's selected configuration."""
    lines = [
        r"\begin{tabular}{llrrlccc}",
        r"\toprule",
        r"\textbf{Environment} & \textbf{Model} & \textbf{Configs} & \textbf{Passed} & \textbf{Selected} & "
        r"\textbf{SR / PL} & \textbf{Paper's rank} & \textbf{Its SR / PL} \\",
        r"\midrule",
    ]
    for outcome in search_outcomes(ranking):
        paper = outcome["paper"]
        paper_cells = ["not searched", MISSING] if paper is None else [str(int(paper["rank"])), _sr_pl(paper)]
        cells = [env_label(outcome["env"]), AGENT_LABELS.get(outcome["agent"], outcome["agent"]),
                 str(outcome["configs"]), str(outcome["passed"]),
                 f"\\texttt{{{latex_escape(outcome['selected']['config'])}}}", _sr_pl(outcome["selected"]),
                 *paper_cells]  # fmt: skip
        lines.append(" & ".join(cells) + r" \\")
    lines += [r"\bottomrule", r"\end{tabular}"]
    return "\n".join(lines) + "\n"


def _sr_pl(row: Mapping[str, Any]) -> str:
    """A candidate's validation SR and PL, '0.97 / 17.03'."""
    return f"{format_number(row['sr'], 2)} / {format_number(row['pl'], 2)}"
