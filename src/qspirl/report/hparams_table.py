"""The paper's fixed-hyperparameter table (§IV-A, its Table III) from the configuration that ran.

The paper's table lists the settings kept unchanged across models (architecture, circuit,
exploration, optimisation, DQN, training, environment); the searched ones are the hyperparameter
table of :mod:`qspirl.report.tables`. Here every value comes from the run's resolved configuration: the
training section (:class:`qspirl.training.config.TrainConfig`), the environment of every size
(:class:`qspirl.env.grid.EnvConfig`) and the hyperparameters of every configured candidate, completed by
their dataclass defaults (:func:`qspirl.agents.hparams.build_params`). A value that differs between sizes or
candidates is listed with where it holds; a value that differs from the paper's is starred and the
note gives the paper's. The layout is the paper's (three columns, one multirow block per group);
like the other tables it is a ``tabular`` fragment that needs booktabs and multirow.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from ..agents.hparams import build_params
from ..constants import AGENT_LABELS
from ..env.grid import EnvConfig
from ..training.config import TrainConfig
from .tables import MISSING, env_label

#: The optimiser of every network (qspirl.training.trainer's DQN learner builds torch.optim.Adam; not a setting).
OPTIMIZER: str = "Adam"
#: Agents whose width is the table's classical and quantum hidden-neuron row, and whose VQC it reports.
CLASSICAL_AGENTS: tuple[str, ...] = ("mlp", "snn")
QUANTUM_AGENTS: tuple[str, ...] = ("qmlp", "qsnn")
STAR: str = r"$^{\ast}$"


@dataclass(frozen=True)
class FixedRow:
    """One row: its group, LaTeX label, the values that ran and the paper's value.

    ``values`` maps where a value holds to the values there: ``""`` when one set holds everywhere,
    else e.g. an environment ("20$\\times$20") or an agent ("QSNN"); empty when nothing ran it.
    """

    group: str
    label: str
    values: dict[str, tuple[Any, ...]]
    paper: Any
    unit: str = ""  # printed after the value, e.g. "steps"

    @property
    def differs(self) -> bool:
        """Whether any value that ran differs from the paper's (no value ran: not)."""
        return any(not _same(value, self.paper) for found in self.values.values() for value in found)


def _same(value: Any, paper: Any) -> bool:
    """Equal as the table compares: numbers by value, anything else as text."""
    numbers = (int, float)
    if isinstance(value, numbers) and isinstance(paper, numbers) and not isinstance(value, bool):
        return math.isclose(float(value), float(paper), rel_tol=1e-12)
    return value == paper


def _one(value: Any) -> dict[str, tuple[Any, ...]]:
    """A setting of the whole run: one value everywhere."""
    return {"": (value,)}


def _sorted(values: Sequence[Any]) -> tuple[Any, ...]:
    """The distinct values, in order (as text where they do not compare)."""
    try:
        return tuple(sorted(set(values)))
    except TypeError:
        return tuple(sorted(set(values), key=str))


def _collapsed(places: Mapping[str, Sequence[Any]]) -> dict[str, tuple[Any, ...]]:
    """Each place's distinct values, sorted; one entry ``""`` when every place has the same ones."""
    found = {where: _sorted(values) for where, values in places.items() if len(values)}
    distinct = set(found.values())
    return {"": distinct.pop()} if len(distinct) == 1 else found


def _per_env(env_configs: Sequence[EnvConfig], read: Callable[[EnvConfig], Any]) -> dict[str, tuple[Any, ...]]:
    """An environment constant of every size."""
    return _collapsed({env_label(env.size): [read(env)] for env in env_configs})


def _per_agent(
    agent_hparams: Mapping[str, Sequence[Mapping[str, Any]]], agents: Sequence[str], name: str
) -> dict[str, tuple[Any, ...]]:
    """A model setting of every candidate of ``agents``, their defaults filled in."""
    return _collapsed(
        {
            AGENT_LABELS[agent]: [
                getattr(build_params(agent, hparams), name) for hparams in agent_hparams.get(agent, ())
            ]
            for agent in agents
        }
    )


def fixed_rows(
    train: TrainConfig,
    env_configs: Sequence[EnvConfig],
    agent_hparams: Mapping[str, Sequence[Mapping[str, Any]]],
) -> list[FixedRow]:
    """The table's rows, in the paper's order, from a run's training section, environments and candidates.

    ``agent_hparams`` maps each configured agent to the hyperparameters of its every candidate (over
    all sizes); agents not configured have no value in the rows they would fill ("--").
    """
    schedule = "env. step" if train.tau_schedule == "per_step" else "episode"

    def model(agents: Sequence[str], name: str) -> dict[str, tuple[Any, ...]]:
        return _per_agent(agent_hparams, agents, name)

    # fmt: off
    # Group, label, the values that ran, the paper's value (its Table III, as printed there), unit.
    rows = [
        FixedRow("Architecture", "Hidden neurons (Classical)", model(CLASSICAL_AGENTS, "hidden"), 30),
        FixedRow("Architecture", "Hidden neurons (Quantum)", model(QUANTUM_AGENTS, "hidden"), 35),
        FixedRow("Quantum circuit", "Qubits $q$", model(QUANTUM_AGENTS, "n_qubits"), 8),
        FixedRow("Quantum circuit", "Variational layers $L$", model(QUANTUM_AGENTS, "n_layers"), 3),
        FixedRow("Exploration", r"$\varepsilon$ (random valid action prob.)", _one(train.epsilon), 0.01),
        FixedRow("Exploration", "Initial temperature $T_0$", _one(train.tau0), 1.0),
        FixedRow("Exploration", f"Temperature decay $\\lambda_T$ (per {schedule})", _one(train.tau_decay), 0.999),
        FixedRow("Exploration", r"Minimum temperature $T_{\min}$", _one(train.tau_min), 0.05),
        FixedRow("Optimization", "Learning rate", _one(train.lr), 0.005),
        FixedRow("Optimization", "Learning rate (Q-table TD step)", _one(train.tabular_lr), 0.005),
        FixedRow("Optimization", "Optimizer", _one(OPTIMIZER), "Adam"),
        FixedRow("Optimization", "Gradient clip norm", _one(train.grad_clip), 1.0),
        FixedRow("DQN", r"Discount factor $\gamma$", _one(train.gamma), 0.9),
        FixedRow("DQN", "Replay buffer capacity", _one(train.buffer_size), 100_000),
        FixedRow("DQN", "Batch size", _one(train.batch_size), 128),
        FixedRow("DQN", "Target network update freq.", _one(train.target_sync), 500, "steps"),
        FixedRow("Training", "Episodes", _one(train.episodes), 800),
        FixedRow("Training", "Learning start (steps)", _one(train.learning_starts), 1000),
        FixedRow("Environment", r"Max steps per episode $T_{\max}$",
                 _per_env(env_configs, lambda e: e.max_steps), 300),
        FixedRow("Environment", "Dynamic obstacle update freq.",
                 _per_env(env_configs, lambda e: e.dynamic_period), 2, "agent steps"),
    ]
    # fmt: on
    return rows


def format_fixed(value: Any, unit: str = "") -> str:
    """A value as the paper prints it: 30, 0.005, 1.0, $10^{5}$, "500 steps", "Every 2 agent steps"."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return MISSING
    if isinstance(value, str):
        text = value
    elif isinstance(value, bool):
        text = str(value)
    elif isinstance(value, int):
        exponent = math.log10(value) if value > 0 else 0.0
        text = f"$10^{{{int(exponent)}}}$" if value >= 10_000 and exponent.is_integer() else str(value)
    else:
        text = repr(float(value))
    if unit == "agent steps":
        return f"Every {text} agent steps"
    return f"{text} {unit}" if unit else text


def _cell(row: FixedRow) -> str:
    """The value cell: one value, or each place's value; a star where it differs from the paper."""
    if not row.values:
        return MISSING

    def text(values: tuple[Any, ...]) -> str:
        return ", ".join(format_fixed(value, row.unit) for value in values)

    if set(row.values) == {""}:
        cell = text(row.values[""])
    else:
        cell = "; ".join(f"{text(values)} ({where})" for where, values in row.values.items())
    return cell + (STAR if row.differs else "")


def fixed_hyperparams_latex(rows: Sequence[FixedRow]) -> str:
    """The rows in the paper's layout: Group, Hyperparameter, Value; the note gives the paper's values that differ."""
    lines = [r"\begin{tabular}{lll}", r"\toprule", r"\textbf{Group} & \textbf{Hyperparameter} & \textbf{Value} \\"]
    groups = list(dict.fromkeys(row.group for row in rows))
    for group in groups:
        block = [row for row in rows if row.group == group]
        lines += [r"\midrule", f"\\multirow{{{len(block)}}}{{*}}{{\\textbf{{{group}}}}}"]
        lines += [f"& {row.label} & {_cell(row)} \\\\" for row in block]
    lines += [r"\bottomrule", r"\end{tabular}"]
    changed = [row for row in rows if row.differs]
    if changed:
        paper = "; ".join(f"{row.label} {format_fixed(row.paper, row.unit)}" for row in changed)
        lines += [r"\par\smallskip", f"{{\\footnotesize {STAR}\\,Differs from the paper's value: {paper}.\\par}}"]
    return "\n".join(lines) + "\n"
