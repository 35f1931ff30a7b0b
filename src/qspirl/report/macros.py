"""The numbers the reproduction report quotes, as LaTeX macros written from the pipeline's tables.

The report's text types no number by hand: it says ``\\qsnnSRtwenty`` (the QSNN's test SR at
20x20, printed as the main table prints it), and :func:`report_numbers` writes the definitions into
``results/paper/numbers.tex``. A macro name is letters only, as TeX needs: per env x agent it is the
agent id, the metric and the grid size in words (``\\qtablePLSEthirty``: the Q-table's PL SE at
30x30); comparisons read ``\\qsnnvssnnSRdeltaforty`` and ``\\qsnnvssnnSRpforty``; the rest are
named for what they count (``\\nTrainSeeds``, ``\\vsPaperAgree``, ``\\hwSPL``). A value that does
not exist (no successful episode, no interval for one seed) prints as ``--``.
"""

from __future__ import annotations

import re
from collections.abc import Iterable, Mapping, Sequence
from typing import Any

import pandas as pd

from ..constants import AGENT_LABELS, N_LAYERS, N_QUBITS, NUM_ACTIONS
from ..env.state import NUM_STATES
from ..evaluation.stats import CONFIDENCE
from .latex import latex_escape
from .paper_comparison import Z_AGREES, format_p, format_signed
from .paper_results import PAPER_HARDWARE, load_paper_results
from .tables import METRICS, MISSING, env_label, format_interval, format_number

#: Significance level the report's counts of significant paired tests use.
ALPHA: float = 0.05
_ONES: tuple[str, ...] = (
    "zero",
    "one",
    "two",
    "three",
    "four",
    "five",
    "six",
    "seven",
    "eight",
    "nine",
    "ten",
    "eleven",
    "twelve",
    "thirteen",
    "fourteen",
    "fifteen",
    "sixteen",
    "seventeen",
    "eighteen",
    "nineteen",
)
_TENS: tuple[str, ...] = ("", "", "twenty", "thirty", "forty", "fifty", "sixty", "seventy", "eighty", "ninety")
_NAME = re.compile(r"^[A-Za-z]+$")


# ----------------------------------------------------------------------------------------------
# Names and values
# ----------------------------------------------------------------------------------------------


def spelled(number: int) -> str:
    """A whole number below 1000 in lower-case words without spaces: 20 → 'twenty', 125 → 'onehundredtwentyfive'."""
    number = int(number)
    if not 0 <= number < 1000:
        raise ValueError(f"spelled() names whole numbers 0..999 (grid sizes); got {number}")
    hundreds, rest = divmod(number, 100)
    words = f"{_ONES[hundreds]}hundred" if hundreds else ""
    if rest or not hundreds:
        words += _ONES[rest] if rest < 20 else _TENS[rest // 10] + (_ONES[rest % 10] if rest % 10 else "")
    return words


def macro(name: str, value: str) -> str:
    """``\\newcommand{\\name}{value}``; a name that is not letters only is an error."""
    if not _NAME.match(name):
        raise ValueError(f"macro name {name!r} must be letters only (TeX control word), e.g. 'qsnnSRtwenty'")
    return f"\\newcommand{{\\{name}}}{{{value}}}"


def _listed(items: Sequence[str]) -> str:
    """'a', 'a and b', 'a, b and c'."""
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]


def _merged(groups: Iterable[Mapping[str, str]]) -> dict[str, str]:
    """One mapping of every group's macros; a name defined twice is an error."""
    merged: dict[str, str] = {}
    for group in groups:
        twice = sorted(set(merged) & set(group))
        if twice:
            raise ValueError(f"macros {twice} are defined twice; give each number one name")
        merged.update(group)
    return merged


# ----------------------------------------------------------------------------------------------
# Macro groups
# ----------------------------------------------------------------------------------------------


def _label(agent: str) -> str:
    """The paper's name of an agent, LaTeX-safe."""
    return AGENT_LABELS.get(agent, latex_escape(agent))


def run_macros(run: Mapping[str, Any]) -> dict[str, str]:
    """What was run, from the config: sizes, agents, episodes, seed sets and the selection threshold.

    ``run`` has ``envs``, ``agents``, ``train_seeds``, ``validation_seeds``, ``test_seeds`` and
    ``max_steps`` (lists), ``train_episodes``, ``threshold`` and ``trajectory_agent``.
    """
    envs, train = [int(env) for env in run["envs"]], [str(int(seed)) for seed in run["train_seeds"]]
    validation, test = list(run["validation_seeds"]), list(run["test_seeds"])
    return {
        "nEnvs": str(len(envs)),
        "envSizes": _listed([env_label(env) for env in envs]),
        "nAgents": str(len(run["agents"])),
        "agentNames": _listed([_label(agent) for agent in run["agents"]]),
        "trajectoryAgent": _label(run["trajectory_agent"]),
        "maxSteps": _listed([str(int(steps)) for steps in sorted(set(run["max_steps"]))]),
        "trainEpisodes": str(int(run["train_episodes"])),
        "nTrainSeeds": str(len(train)),
        "trainSeeds": _listed(train),
        "nValidationSeeds": str(len(validation)),
        "validationSeeds": f"{validation[0]}--{validation[-1]}",
        "nTestSeeds": str(len(test)),
        "testSeeds": f"{test[0]}--{test[-1]}",
        "selectionThreshold": f"{float(run['threshold']):g}",
    }


def method_macros() -> dict[str, str]:
    """Constants of the method and of the statistics, from the library that uses them."""
    paper_episodes = sorted({int(n) for n in load_paper_results()["n_episodes"]})
    return {
        "nStates": str(NUM_STATES),
        "nActions": str(NUM_ACTIONS),
        "nQubits": str(N_QUBITS),
        "nLayers": str(N_LAYERS),
        "confidenceLevel": f"{100 * CONFIDENCE:g}\\%",
        "significanceLevel": f"{ALPHA:g}",
        "zAgrees": f"{Z_AGREES:g}",
        "paperTestEpisodes": _listed([str(n) for n in paper_episodes]),
    }


def main_macros(main: pd.DataFrame) -> dict[str, str]:
    """Per env x agent of the main table: each metric and its SE as printed, its config, its seed interval."""
    macros: dict[str, str] = {}
    for _, row in main.iterrows():
        stem, size = str(row["agent"]), spelled(row["env"])
        for metric, (_, decimals, se_decimals, _) in METRICS.items():
            name = metric.upper()
            macros[f"{stem}{name}{size}"] = format_number(row[metric], decimals)
            macros[f"{stem}{name}SE{size}"] = format_number(row[f"{metric}_se"], se_decimals)
            macros[f"{stem}{name}seeds{size}"] = format_interval(
                row[f"{metric}_seed_mean"], row[f"{metric}_seed_low"], row[f"{metric}_seed_high"], decimals
            )
        macros[f"{stem}Config{size}"] = f"\\texttt{{{latex_escape(row['config'])}}}"
    return macros


def comparison_macros(comparison: pd.DataFrame) -> dict[str, str]:
    """Agent against agent: each difference and its p-value, and how many tests are significant."""
    macros = {
        "nPairedTests": str(len(comparison)),
        "nSignificant": str(int((comparison["p"].astype(float) < ALPHA).sum())),
    }
    for _, row in comparison.iterrows():
        stem = f"{row['agent_a']}vs{row['agent_b']}{str(row['metric']).upper()}"
        size = spelled(row["env"])
        macros[f"{stem}delta{size}"] = format_signed(float(row["delta"]), METRICS[row["metric"]][1])
        macros[f"{stem}p{size}"] = format_p(row["p"])
    return macros


def paper_macros(versus: pd.DataFrame, claims: pd.DataFrame) -> dict[str, str]:
    """How many numbers agree with the paper, and how many of its claims hold."""
    verdicts = versus["verdict"].value_counts()
    holds = claims["holds"].astype("boolean")
    checked, held = int(holds.notna().sum()), int(holds.sum())
    return {
        "vsPaperRows": str(len(versus)),
        "vsPaperAgree": str(int(verdicts.get("agrees", 0))),
        "vsPaperDiffer": str(int(verdicts.get("differs", 0))),
        "vsPaperUndetermined": str(int(verdicts.get("undetermined", 0))),
        "claimsChecked": str(checked),
        "claimsHold": str(held),
        "claimsFail": str(checked - held),
        "claimsUncheckable": str(int(holds.isna().sum())),
        "claimsBasis": latex_escape(str(claims["basis"].iloc[0])),
    }


def hardware_macros(metrics: Mapping[str, Any]) -> dict[str, str]:
    """The hardware episode's backend, shots, outcome and metrics, beside the paper's one episode."""
    return {
        "hwBackend": f"\\texttt{{{latex_escape(metrics.get('backend', MISSING))}}}",
        "hwBackendId": str(metrics.get("backend", MISSING)),  # names its files (hardware_<backend>.tex)
        "hwShots": str(metrics.get("shots", MISSING)),
        "hwSeed": str(metrics.get("seed", MISSING)),
        "hwSteps": str(metrics.get("steps", MISSING)),
        "hwOutcome": latex_escape(str(metrics.get("outcome", MISSING)).replace("_", " ")),
        "hwSR": format_number(metrics.get("sr"), 0),
        "hwSPL": format_number(metrics.get("spl"), 4),
        "hwPL": format_number(metrics.get("pl"), 2),
        "hwTR": format_number(metrics.get("tr"), 3),
        "hwAgreement": format_number(metrics.get("action_agreement"), 3),
        "paperHwBackend": f"\\texttt{{{latex_escape(PAPER_HARDWARE['backend'])}}}",
        "paperHwShots": str(PAPER_HARDWARE["shots"]),
        "paperHwSR": format_number(PAPER_HARDWARE["success"], 0),
        "paperHwSPL": format_number(PAPER_HARDWARE["spl"], 4),
        "paperHwPL": format_number(PAPER_HARDWARE["pl"], 2),
        "paperHwTR": format_number(PAPER_HARDWARE["tr"], 3),
    }


def circuit_macros(metrics: Mapping[str, Any]) -> dict[str, str]:
    """The hardware circuit's size before and after transpilation (rule render_circuit's ``circuit.json``)."""
    return {
        "circuitBackend": f"\\texttt{{{latex_escape(metrics.get('backend', MISSING))}}}",
        "circuitBackendId": str(metrics.get("backend", MISSING)),  # names its file (circuit_<backend>.pdf)
        "circuitParameters": str(metrics.get("n_parameters", MISSING)),
        "circuitLogicalDepth": str(metrics.get("logical_depth", MISSING)),
        "circuitDepth": str(metrics.get("transpiled_depth", MISSING)),
        "circuitTwoQubit": str(metrics.get("two_qubit_gates", MISSING)),
        "circuitOptLevel": str(metrics.get("optimization_level", MISSING)),
    }


def noisy_macros(summary: pd.DataFrame) -> dict[str, str]:
    """The noisy evaluation (``results/tables/noisy_eval.parquet``): each condition's metrics and SEs.

    Names read ``\\noisySRdevicenoise``: the condition's letters, lower-case, last. ``\\noisyStates``
    says whose circuits ran: all of the Q-table's states or a sample (``hardware.noisy_eval_states``).
    """
    ran = int(summary["n_states"].min())
    macros = {"noisyStates": f"all {NUM_STATES}" if ran == NUM_STATES else f"{ran} of the {NUM_STATES}"}
    for _, row in summary.iterrows():
        condition = re.sub("[^a-z]", "", str(row["condition"]).lower())
        for metric, (_, decimals, se_decimals, _) in METRICS.items():
            macros[f"noisy{metric.upper()}{condition}"] = format_number(row[metric], decimals)
            macros[f"noisy{metric.upper()}SE{condition}"] = format_number(row[f"{metric}_se"], se_decimals)
    return macros


# ----------------------------------------------------------------------------------------------
# The file
# ----------------------------------------------------------------------------------------------


def numbers_latex(macros: Mapping[str, str]) -> str:
    """The macro file: a comment saying where it comes from, then one definition per line."""
    header = "% Generated by the numbers rule (qspirl.report.macros.report_numbers) from results/tables; do not edit."
    return "\n".join([header, *(macro(name, value) for name, value in macros.items())]) + "\n"


def report_numbers(
    run: Mapping[str, Any],
    main: pd.DataFrame,
    comparison: pd.DataFrame,
    versus: pd.DataFrame,
    claims: pd.DataFrame,
    hardware: Mapping[str, Any] | None = None,
    noisy: pd.DataFrame | None = None,
    commit: str | None = None,
    circuit: Mapping[str, Any] | None = None,
) -> str:
    """``numbers.tex`` of the report: run, method, tables, and the hardware, noisy and circuit macros when given."""
    commit_macro = {"gitCommit": f"\\texttt{{{latex_escape(commit or 'unknown')}}}"}
    groups = [
        run_macros(run),
        method_macros(),
        main_macros(main),
        comparison_macros(comparison),
        paper_macros(versus, claims),
        commit_macro,
    ]
    if hardware is not None:
        groups.append(hardware_macros(hardware))
    if noisy is not None:
        groups.append(noisy_macros(noisy))
    if circuit is not None:
        groups.append(circuit_macros(circuit))
    return numbers_latex(_merged(groups))
