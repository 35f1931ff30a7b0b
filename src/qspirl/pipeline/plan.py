"""What the workflow builds for a config: its runs, the keys of its aggregated tables and its optional parts.

The Snakefile's input and params functions (``workflow/rules/*.smk``) are thin wrappers: they turn
what :class:`Plan` computes from the validated config into the rules' file paths. Everything here is
a function of the config alone, so it is tested without Snakemake (``tests/unit/pipeline/test_plan.py``).
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..constants import AGENTS, SKIP_BACKEND
from ..hardware.backend_names import hardware_for, noisy_eval_enabled
from ..report.latex_document import OPTIONAL_SECTIONS
from ..report.tables import FAMILIES
from ..training.bundles import RunSpec, group_bundles
from ..training.twins import twin_sources
from .config import candidates, search_space, seed_list
from .validation import ablation_variants
from .variants import BASELINE, Variant

#: The ``hardware`` keys that pick the selected run the backend plays (grid size and agent). They
#: are the hardware rules' inputs, not the backend's settings: no fields of ``HardwareConfig``, and
#: left out of a job's section (:func:`hardware_settings`), so setting them reruns no hardware job.
HARDWARE_RUN_KEYS: tuple[str, ...] = ("env", "agent")

#: A run's directory under the results directory (workflow/rules/common.smk ``RUN``, ``qspirl train``).
RUN_DIR: str = "runs/{env}/{agent}/{cfg}/seed{seed}"

#: Runs per training job of each agent unless ``train.bundle`` says otherwise (chosen, docs/choices.md):
#: fewer for the quantum agents, whose circuits make a run slower and larger.
DEFAULT_BUNDLE: dict[str, int] = {"qtable": 16, "mlp": 16, "snn": 16, "qmlp": 8, "qsnn": 8}

#: The agents whose selected run the hardware path can play: it builds and checks the QSNN's VQC
#: (:func:`qspirl.hardware.exact.check_qsnn`), so the schema's ``hardware.agent`` enum is this.
HARDWARE_AGENTS: tuple[str, ...] = ("qsnn",)


def hardware_settings(hardware: Mapping[str, Any], backend: str) -> dict[str, Any]:
    """The ``hardware`` section of a job on ``backend`` without :data:`HARDWARE_RUN_KEYS`: what
    ``HardwareConfig.from_dict`` takes (``hardware_for``: refused for a bad name or a missing token)."""
    return hardware_for({key: value for key, value in hardware.items() if key not in HARDWARE_RUN_KEYS}, backend)


def bundle_sizes(setting: int | Mapping[str, int] | None) -> dict[str, int]:
    """Agent → runs per training job of ``train.bundle``: one number for every agent, or a mapping of
    some agents (the others keep :data:`DEFAULT_BUNDLE`, one run for an agent not there); None: the defaults."""
    if setting is not None and not isinstance(setting, Mapping):
        return dict.fromkeys(AGENTS, int(setting))
    defaults = {agent: DEFAULT_BUNDLE.get(agent, 1) for agent in AGENTS}
    return {**defaults, **{agent: int(size) for agent, size in (setting or {}).items()}}


#: Memory (MB) a bundle asks for per run beyond its first: a run's own networks, optimiser state
#: and replay buffer (at most ~25 MB with stored spike trains at T = 30). Measured: bundles of five
#: runs peaked at 406–471 MB resident in all (results/benchmarks/train/, docs/slurm.md).
MEM_PER_EXTRA_RUN_MB: int = 100


def bundle_budget(budget: Mapping[str, int], size: int) -> dict[str, int]:
    """``mem_mb`` and ``runtime`` of a job of ``size`` runs from one run's (``resources.train.<agent>``).

    The runtime is ``size`` runs' one after the other, an upper bound: a bundle trains them 1.6–4×
    faster than that (benchmarks/README.md). The memory is one run's plus
    :data:`MEM_PER_EXTRA_RUN_MB` for each further run (one process and one torch for all).
    """
    mem_mb, runtime = int(budget["mem_mb"]), int(budget["runtime"])
    return {"mem_mb": mem_mb + (size - 1) * MEM_PER_EXTRA_RUN_MB, "runtime": runtime * size}


#: The priority of a training job whose bundle an interrupted job checkpointed: above every estimate.
RESUME_PRIORITY: int = 10**9
#: The priority of the jobs that follow training (the runs' Q-tables, validation and test episodes,
#: the twins' copies, the selections, the selected tables and their evaluation, the hardware runs,
#: the ledger variants' tables and tests): above every training
#: job's, so that each runs once its inputs exist, beside the later bundles' training, not all after
#: the last bundle while a core idles (the noisy evaluation takes minutes on one core). Not done by
#: giving training negative priorities: Snakemake's MILP scheduler maximises the sum of the
#: scheduled jobs' priorities, so it would leave a core idle rather than start such a job.
FOLLOW_UP_PRIORITY: int = 2 * RESUME_PRIORITY


#: CPU milliseconds of one run's environment step in a bundle of five, per agent: a fixed part and one
#: per spiking time step T, fitted to ``make paper``'s fifteen bundles (results/benchmarks/train/, at
#: commit 9f1a0f5 on the 2-core AMD EPYC; the SNN at T = 5, 10, 20: 1.6, 2.4, 4.6 ms, the QSNN 4.2,
#: 4.9, 6.1). They order the training jobs only (:func:`train_cost`); an agent not listed counts
#: :data:`DEFAULT_STEP_COST_MS`.
STEP_COST_MS: dict[str, tuple[float, float]] = {
    "qtable": (0.16, 0.0),
    "mlp": (0.5, 0.0),
    "snn": (0.6, 0.2),
    "qmlp": (3.1, 0.0),
    "qsnn": (3.7, 0.12),
}
#: The cost per step of an agent :data:`STEP_COST_MS` does not list (one added to the project): the MLP's twice.
DEFAULT_STEP_COST_MS: tuple[float, float] = (1.0, 0.0)


def train_cost(agent: str, env: int, hparams: Sequence[Mapping[str, Any]], episodes: int) -> float:
    """Estimated CPU-seconds of a bundle of runs with these ``hparams``: each run's environment steps,
    about ``episodes`` × the grid's size (800 episodes are ~16,500 steps at 20×20, 24,000 at 30×30,
    32,000 at 40×40, for every agent), at its agent's cost per step (:data:`STEP_COST_MS`)."""
    fixed, per_step = STEP_COST_MS.get(agent, DEFAULT_STEP_COST_MS)
    return sum(episodes * env * (fixed + per_step * run.get("num_steps", 0)) for run in hparams) / 1000


def train_priority(cost_seconds: float, checkpointed: bool) -> int:
    """A training job's Snakemake priority: a checkpointed bundle first (a restarted search finishes
    what it had started), then the longest first by its estimated CPU time (:func:`train_cost`), so
    that the long bundles start at once and the short ones fill the cores in at the end."""
    return RESUME_PRIORITY if checkpointed else min(max(1, round(cost_seconds)), RESUME_PRIORITY - 1)


@dataclass(frozen=True)
class Bundle:
    """One training job: runs of one env × agent that train in one process (qspirl.training.bundles)."""

    env: int
    agent: str
    #: Its place among the env × agent's bundles, from 0.
    index: int
    #: (config id, training seed) of its runs, in the order they train.
    members: tuple[tuple[str, int], ...]

    @property
    def name(self) -> str:
        """``{env}_{agent}_{index:03d}``: unique in the plan, and usable in a rule name."""
        return f"{self.env}_{self.agent}_{self.index:03d}"


def family_agents() -> list[str]:
    """The agents the hyperparameter table reports (the classical and quantum member of each family)."""
    return [agent for family in FAMILIES for agent in family[1:]]


def family_search_space(config: Mapping[str, Any]) -> dict[str, dict[str, list[Any]]]:
    """Family label → hyperparameter → the values searched (its classical and quantum agent together)."""
    return {group: search_space(config, [classical, quantum]) for group, classical, quantum in FAMILIES}


@dataclass(frozen=True)
class Plan:
    """The config expanded once: envs, agents, seeds, every env × agent's candidates, the variants."""

    envs: list[int]
    agents: list[str]
    train_seeds: list[int]
    #: The reported run of a selected config is its first training seed; None when single runs
    #: compete (``selection.unit: run``), where it is known only after selection.
    reported_seed: int | None
    #: (env, agent) → config id → its hyperparameters, key-sorted (reordering YAML keys reruns nothing).
    candidates: dict[tuple[int, str], dict[str, dict[str, Any]]]
    validation_seeds: list[int]
    test_seeds: list[int]
    #: The ledger's variants (``ablation.variants``) by name.
    variants: dict[str, Variant]
    #: ``hardware.backend``, and the selected run the backend plays (``hardware.env``, ``hardware.agent``).
    backend: str
    hardware_env: int
    hardware_agent: str
    noisy_eval_on: bool
    #: Agent → runs per training job (``train.bundle``, :func:`bundle_sizes`).
    bundle_sizes: dict[str, int]
    #: Whether a run that another run trains to the bit copies that run's files (``train.twins: copy``).
    copy_twins: bool = True

    @classmethod
    def of(cls, config: Mapping[str, Any]) -> Plan:
        """The plan of a validated config (schema defaults filled)."""
        envs = [int(size) for size in config["envs"]]
        agents = list(config["agents"])
        train_seeds = [int(seed) for seed in config["seeds"]["train"]]
        hardware = config["hardware"]
        return cls(
            envs=envs,
            agents=agents,
            train_seeds=train_seeds,
            reported_seed=train_seeds[0] if config["selection"]["unit"] == "config" else None,
            candidates={
                (env, agent): {
                    cid: dict(sorted(hparams.items())) for cid, hparams in candidates(config, env, agent).items()
                }
                for env in envs
                for agent in agents
            },
            validation_seeds=seed_list(config, "validation"),
            test_seeds=seed_list(config, "test"),
            variants={variant.name: variant for variant in ablation_variants(config)},
            backend=hardware["backend"],
            hardware_env=int(hardware["env"]),
            hardware_agent=hardware["agent"],
            noisy_eval_on=noisy_eval_enabled(hardware),
            bundle_sizes=bundle_sizes((config.get("train") or {}).get("bundle")),
            copy_twins=(config.get("train") or {}).get("twins", "copy") == "copy",
        )

    # ------------------------------------------------------------------------------------------
    # Runs
    # ------------------------------------------------------------------------------------------

    def runs_of(self, env: int | str, agent: str, seed: int | str | None = None) -> list[tuple[str, int]]:
        """(config id, training seed) of every candidate run of an env × agent, in a stable order.

        With ``seed``, only the candidate configs' runs with that training seed.
        """
        return [
            (cid, run_seed)
            for cid in self.candidates[(int(env), agent)]
            for run_seed in self.train_seeds
            if seed is None or run_seed == int(seed)
        ]

    def hparams_of(self, env: int | str, agent: str, cfg: str) -> dict[str, Any]:
        """The hyperparameters of config id ``cfg``; a ValueError naming the configured ones if it is none."""
        found = self.candidates.get((int(env), agent), {})
        if cfg not in found:
            raise ValueError(
                f"config {cfg!r} is not a candidate of {agent} at env {env}; configured: {', '.join(found) or 'none'}"
            )
        return found[cfg]

    def paper_choices(self, default: Mapping[str, Any]) -> dict[tuple[int, str], str | None]:
        """The config id of the paper's selected hyperparameters of every env × agent: the default
        config's (``config/config.yaml``, ``default``) one candidate there, if this run has it among its
        own candidates; None otherwise."""
        choices: dict[tuple[int, str], str | None] = {}
        for env, agent in self.pairs():
            found = list(candidates(default, env, agent))
            choice = found[0] if len(found) == 1 else None
            choices[(env, agent)] = choice if choice in self.candidates[(env, agent)] else None
        return choices

    @property
    def search(self) -> bool:
        """True when some env × agent has more than one candidate config (the ranking table)."""
        return any(len(found) > 1 for found in self.candidates.values())

    def run_dir(self, env: int | str, agent: str, cfg: str, seed: int | str, results: Path = Path("results")) -> Path:
        """The directory of one run under ``results`` (:data:`RUN_DIR`)."""
        return results / RUN_DIR.format(env=env, agent=agent, cfg=cfg, seed=seed)

    def run_spec(
        self, env: int | str, agent: str, cfg: str, seed: int | str, results: Path = Path("results")
    ) -> RunSpec:
        """One run as the trainer takes it: agent, the config's hyperparameters, seed, run directory."""
        return RunSpec(agent, self.hparams_of(env, agent, cfg), int(seed), self.run_dir(env, agent, cfg, seed, results))

    def bundles_of(self, env: int | str, agent: str) -> list[Bundle]:
        """The training jobs of an env × agent: its runs (every candidate's on every training seed)
        grouped by what they must share (:func:`~qspirl.training.bundles.group_bundles`) and cut at
        the agent's bundle size, less the twins (:meth:`twins_of`), which copy their source's files.

        The runs go seed by seed (every candidate of the first seed, then of the second, …),
        not in :meth:`runs_of`'s order, so a training seed added at the end of ``seeds.train`` changes
        only the last, unfilled bundle of each group (whose old runs then retrain with the new ones)
        and adds new ones: every other bundle keeps its runs and its outputs stay up to date (a
        bundle whose runs change reruns, as its params do; docs/pipeline.md).
        """
        specs = self._specs(env, agent)
        twins = self._twins(specs)
        groups = group_bundles([spec for run, spec in specs.items() if run not in twins], self.bundle_sizes[agent])
        by_dir = {spec.out_dir: run for run, spec in specs.items()}
        return [
            Bundle(int(env), agent, index, tuple(by_dir[spec.out_dir] for spec in group))
            for index, group in enumerate(groups)
        ]

    def twins_of(self, env: int | str, agent: str) -> dict[tuple[str, int], tuple[str, int]]:
        """The runs of an env × agent that another of its runs trains to the bit, each → that run, as
        (config id, training seed): none with ``train.twins: train``. A twin is not trained; its
        files are its source's, with its own hyperparameters (rule twins, :mod:`qspirl.training.twins`).
        """
        return self._twins(self._specs(env, agent))

    def _twins(self, specs: Mapping[tuple[str, int], RunSpec]) -> dict[tuple[str, int], tuple[str, int]]:
        """:meth:`twins_of` from an env × agent's :meth:`_specs`."""
        if not self.copy_twins:
            return {}
        by_dir = {spec.out_dir: run for run, spec in specs.items()}
        return {by_dir[twin]: by_dir[source] for twin, source in twin_sources(specs.values()).items()}

    def _specs(self, env: int | str, agent: str) -> dict[tuple[str, int], RunSpec]:
        """Every run of an env × agent → its RunSpec, seed by seed (every candidate of the first seed, …)."""
        return {
            (cid, seed): self.run_spec(env, agent, cid, seed)
            for seed in self.train_seeds
            for cid in self.candidates[(int(env), agent)]
        }

    def bundles(self) -> list[Bundle]:
        """The training jobs of the config: :meth:`bundles_of` every env × agent."""
        return [bundle for env, agent in self.pairs() for bundle in self.bundles_of(env, agent)]

    def pairs(self, agents: Iterable[str] | None = None) -> list[list[Any]]:
        """[env, agent] of every configured env × agent (optionally only some agents)."""
        wanted = None if agents is None else set(agents)
        chosen = [agent for agent in self.agents if wanted is None or agent in wanted]
        return [[env, agent] for env in self.envs for agent in chosen]

    def seed_keys(self) -> list[list[Any]]:
        """[env, agent, training seed] of every selected config's every run."""
        return [[env, agent, seed] for env, agent in self.pairs() for seed in self.train_seeds]

    def ledger_keys(self) -> dict[str, list[list[Any]]]:
        """[variant, env, agent, seed] of every ledger test-episode file, [env, agent, seed] of every validation one."""
        test, validation = [], []
        for env in self.envs:
            for agent in self.agents:
                for seed in self.train_seeds:
                    test.append([BASELINE, env, agent, seed])
                    validation.append([env, agent, seed])
                    for name, variant in self.variants.items():
                        if agent in variant.agents and variant.tested:
                            test.append([name, env, agent, seed])
        return {"test": test, "validation": validation}

    # ------------------------------------------------------------------------------------------
    # The optional parts
    # ------------------------------------------------------------------------------------------

    @property
    def hardware_configured(self) -> bool:
        """True when the config trains the run the hardware rules play (``hardware.env`` × ``hardware.agent``)."""
        return self.hardware_env in self.envs and self.hardware_agent in self.agents

    @property
    def hardware_skipped_with_warning(self) -> bool:
        """True when a backend is named but the config does not train the run it would play."""
        return not self.hardware_configured and self.backend != SKIP_BACKEND

    @property
    def noisy_eval(self) -> bool:
        """True when the noisy evaluation's rules exist (``hardware.noisy_eval``, null: local backends)."""
        return self.hardware_configured and self.noisy_eval_on

    @property
    def hardware_built(self) -> bool:
        """True when ``all`` builds the hardware episode and the circuit figure."""
        return self.hardware_configured and self.backend != SKIP_BACKEND

    @property
    def noisy_eval_built(self) -> bool:
        """True when ``all`` builds the noisy evaluation and its figure."""
        return self.noisy_eval and self.backend != SKIP_BACKEND

    @property
    def hyperparams_table(self) -> bool:
        """True when the run has an agent the hyperparameter table reports."""
        return any(agent in self.agents for agent in family_agents())

    @property
    def seed_study(self) -> bool:
        """True with more than one training seed (the seed-study figure)."""
        return len(self.train_seeds) > 1

    @property
    def ledger(self) -> bool:
        """True when the config has ledger variants."""
        return bool(self.variants)

    def report_sections(self) -> list[str]:
        """The optional report sections (``latex_document.OPTIONAL_SECTIONS``) that ``all`` builds, in order."""
        on = {
            "hyperparams": self.hyperparams_table,
            "seeds": self.seed_study,
            "search": self.search,
            "hardware": self.hardware_built,
            "circuit": self.hardware_built,
            "noisy": self.noisy_eval_built,
            "ledger": self.ledger,
        }
        return [name for name in OPTIONAL_SECTIONS if on[name]]


def variant_draws(config: Mapping[str, Any], variant: Variant) -> int:
    """The encoding draws of a variant's Q-table: its own value for a conversion variant, else the config's."""
    if variant.switch == "qtable.encoding_draws":
        return int(variant.value)
    return int(config["qtable"]["encoding_draws"])


def owns_table(variant: Variant | None) -> bool:
    """True when a variant's test episodes read its own Q-table (it retrains or converts), not the default run's."""
    return variant is not None and (variant.trains or variant.converts)
