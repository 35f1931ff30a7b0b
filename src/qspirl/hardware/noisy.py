"""The noisy evaluation (``hardware.noisy_eval``): the Q-table realised on the backend, over all test seeds.

It asks what the one episode cannot: how the backend's noise moves SR, SPL, PL and TR over all test
seeds. The greedy policy only ever reads the 2560-state Q-table, so the 2560 circuits (one per
state, the state's fixed rates as inputs) run once per condition, batched: one PUB of 256 parameter
sets per job on a local simulator (ten jobs), a single job on an IBM backend; ``hardware.noisy_eval_states``
runs a uniform sample of them instead, the other rows keeping the exact values. The conditions: shot
noise alone (noiseless Aer) and the configured backend (device noise plus shot noise). Each state's
measured ⟨Z⟩ goes through the classical head into a noisy Q-table, and that table is played on the
test seeds like the exact one. That is one noisy draw per state frozen into a table, not fresh
noise at every visit as the online episode has. Each batch is logged (and its job id as it is
submitted), with an optional progress bar per condition.
"""

from __future__ import annotations

from . import qiskit_extra  # noqa: F401  (first: names the extra to install when Qiskit is missing)

# isort: split

import logging
import time
from collections.abc import Iterable
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
import pandas as pd
from qiskit.providers import BackendV2
from tqdm.auto import tqdm

from ..agents.networks import QSNN, QNetwork
from ..constants import NOISELESS_BACKEND, PROTOCOLS
from ..env import state as state_codec
from ..env.grid import EnvConfig
from ..evaluation.evaluate import evaluate_policy
from ..evaluation.metrics import SUMMARY_KEYS, of_protocol, summarize
from ..training.qtable import greedy_policy
from .backends import open_backend
from .config import HardwareConfig
from .exact import head_qs
from .runner import circuit_runner, set_up

log = logging.getLogger(__name__)

#: States per batched job on a local simulator: a job holds all its bound circuits at once, ~2 MB
#: each on FakeFez's 156 qubits, so the 2560 in one job would take ~5 GB. IBM backends take one job.
LOCAL_JOB_STATES: int = 256
#: Conditions of the noisy evaluation, in table order: the Q-table itself, shot noise alone
#: (noiseless Aer), and the configured backend (its device noise plus shot noise).
NOISY_CONDITIONS: tuple[str, ...] = ("exact", "shot_noise", "device_noise")
#: How the LaTeX table names each condition.
NOISY_LABELS: dict[str, str] = {"exact": "Exact (Q-table)", "shot_noise": "Shot noise", "device_noise": "Device noise"}
#: Columns of ``results/tables/noisy_eval.parquet``, one row per condition. ``shots`` is 0 for the
#: exact ⟨Z⟩; ``n_states`` counts the states whose circuit ran (2560 in the pipeline) and
#: ``changed_actions`` is the share of them whose greedy action differs from the exact table's.
NOISY_COLUMNS: tuple[str, ...] = (
    "condition",
    "backend",
    "backend_name",
    "shots",
    *SUMMARY_KEYS,
    "n_states",
    "changed_actions",
    "mean_abs_z_error",
    "job_ids",
    "seconds",
    "protocol",
    "sr_unmasked",
    "spl_unmasked",
    "sr_masked",
    "spl_masked",
)
#: What the noisy evaluation did, in words, for its outputs' metadata.
NOISY_METHOD: str = (
    "per condition, the circuit of every state (its fixed spike rates from the encoding seed as inputs) ran "
    "once, in batched Estimator jobs (one PUB of many states each); the measured <Z> went through the "
    "classical head into a noisy Q-table, which was played greedily on the test seeds: one noisy draw per "
    "state frozen into a table, not fresh noise at every visit"
)
#: The ``backend`` of the exact condition: the Q-table's own simulator, no circuit run.
EXACT_BACKEND: str = "exact"


@dataclass(frozen=True)
class NoisyTable:
    """One condition's Q-table: each state's ⟨Z⟩ measured once and frozen (not re-drawn at each visit)."""

    condition: str
    backend: str
    backend_name: str
    shots: int  # 0: exact expectation values
    z: np.ndarray  # (2560, q)
    q: np.ndarray  # (2560, 5)
    states: np.ndarray  # indices of the states whose circuit ran; the other rows are the exact ones
    job_ids: tuple[str, ...] = ()
    seconds: float = 0.0  # the batched jobs, from binding the parameters to the results
    circuit: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class NoisyEval:
    """The noisy evaluation: each condition's table, its test episodes, and one summary row each."""

    tables: dict[str, NoisyTable]
    episodes: dict[str, pd.DataFrame]
    summary: pd.DataFrame
    rates: np.ndarray  # (2560, q) circuit inputs of every state


def batch_seed(seed: int, condition: str, job: int) -> int:
    """Simulator seed of one batched job of a condition; Aer derives each circuit's own seed from it."""
    entropy = [seed, NOISY_CONDITIONS.index(condition), job]
    return int(np.random.SeedSequence(entropy, spawn_key=(1,)).generate_state(1, np.uint32)[0]) + 1


def evaluated_states(config: HardwareConfig) -> np.ndarray:
    """The sorted indices of the states whose circuits run: all of them, or a uniform sample without
    replacement of ``config.noisy_eval_states`` drawn from ``config.seed`` (fewer jobs; an unbiased
    estimate of the changed-action share, while SR and SPL then play a table only partly noisy)."""
    count = config.noisy_eval_states
    if count is None:
        return np.arange(state_codec.NUM_STATES)
    rng = np.random.default_rng(np.random.SeedSequence(config.seed, spawn_key=(2,)))
    return np.sort(rng.choice(state_codec.NUM_STATES, size=count, replace=False))


def job_chunks(states: np.ndarray, config: HardwareConfig) -> list[np.ndarray]:
    """The states of each batched job: :data:`LOCAL_JOB_STATES` at most on a local simulator, else all."""
    size = LOCAL_JOB_STATES if config.local else max(states.size, 1)
    return [states[start : start + size] for start in range(0, states.size, size)]


def backend_table(
    network: QSNN,
    rates: np.ndarray,
    exact: NoisyTable,
    states: np.ndarray,
    backend: BackendV2,
    config: HardwareConfig,
    condition: str,
    threads: int = 1,
    progress: bool = False,
) -> NoisyTable:
    """The Q-table whose rows ``states`` come from ``backend``: their circuits in one PUB per job (see job_chunks).

    Each batch is logged when done; ``progress`` shows a bar over the batches.
    """
    chunks = job_chunks(states, config)
    log.info("%s on %s: %d states in %d batched job(s)", condition, config.backend, states.size, len(chunks))
    with circuit_runner(network, backend, config, threads) as (runner, circuit):
        started = time.perf_counter()
        jobs = []
        for job, chunk in enumerate(tqdm(chunks, disable=not progress, desc=condition, unit="job")):
            label = f"{condition} batch {job + 1}/{len(chunks)}"
            jobs.append(runner.expvals(rates[chunk], batch_seed(config.seed, condition, job), label))
            elapsed = time.perf_counter() - started
            log.info("%s: %d states done (%.1f s since the first batch)", label, chunk.size, elapsed)
        seconds = time.perf_counter() - started
    z_states = np.concatenate([evs for evs, _, _ in jobs])
    z, q = exact.z.copy(), exact.q.copy()
    z[states], q[states] = z_states, head_qs(network, z_states)
    job_ids = tuple(job_id for _, job_id, _ in jobs)
    return NoisyTable(condition, config.backend, backend.name, jobs[0][2], z, q, states, job_ids, seconds, circuit)


def noisy_summary_row(
    noisy: NoisyTable, exact: NoisyTable, episodes: pd.DataFrame, protocol: str = "unmasked"
) -> dict[str, Any]:
    """One condition's summary: SR, SPL, PL, TR ± SE under ``protocol``, SR and SPL under both, and how far
    its table lies from the exact one."""
    states = noisy.states
    changed = greedy_policy(noisy.q[states]) != greedy_policy(exact.q[states])
    both = {name: summarize(of_protocol(episodes, name)) for name in PROTOCOLS}
    return {
        "condition": noisy.condition,
        "backend": noisy.backend,
        "backend_name": noisy.backend_name,
        "shots": noisy.shots,
        **both[protocol],
        "n_states": int(states.size),
        "changed_actions": float(changed.mean()),
        "mean_abs_z_error": float(np.abs(noisy.z[states] - exact.z[states]).mean()),
        "job_ids": list(noisy.job_ids),
        "seconds": noisy.seconds,
        "protocol": protocol,
        **{f"{metric}_{name}": both[name][metric] for name in PROTOCOLS for metric in ("sr", "spl")},
    }


def run_noisy_eval(
    network: QNetwork,
    table: np.ndarray,
    env_config: EnvConfig,
    config: HardwareConfig,
    encoding_seed: int,
    seeds: Iterable[int],
    threads: int = 1,
    states: Iterable[int] | None = None,
    protocol: str = "unmasked",
    progress: bool = False,
) -> NoisyEval:
    """The Q-table exact, with shot noise alone and on ``config.backend``, each played greedily on ``seeds``
    under both protocols; the summary's metrics are ``protocol``'s, with SR and SPL of both beside them.

    Every noisy table holds one measured realisation per state, frozen (see the module docstring).
    The circuits run are those of :func:`evaluated_states` (``hardware.noisy_eval_states``), or of
    the state indices ``states`` where given; the other rows keep their exact values. Each batched job is logged;
    ``progress`` shows a bar per condition.
    """
    chosen = evaluated_states(config) if states is None else np.unique(np.fromiter(states, dtype=int))
    setup = set_up(network, table, config, encoding_seed)
    network, rates = setup.network, setup.rates
    every = np.arange(state_codec.NUM_STATES)
    exact = NoisyTable("exact", EXACT_BACKEND, "qspirl.vqc", 0, setup.z_exact, np.asarray(table, dtype=float), every)
    noiseless = replace(config, backend=NOISELESS_BACKEND)
    tables = {
        "exact": exact,
        "shot_noise": backend_table(
            network, rates, exact, chosen, open_backend(noiseless), noiseless, "shot_noise", threads, progress
        ),
        "device_noise": backend_table(
            network, rates, exact, chosen, setup.backend, config, "device_noise", threads, progress
        ),
    }
    seeds = [int(seed) for seed in seeds]
    log.info("playing the %d tables greedily on %d test seeds", len(tables), len(seeds))
    episodes = {name: evaluate_policy(noisy.q, env_config, seeds) for name, noisy in tables.items()}
    rows = [noisy_summary_row(tables[name], exact, episodes[name], protocol) for name in NOISY_CONDITIONS]
    for row in rows:
        log.info(
            "%s: SR %.3f, changed actions %.3f, mean |Δ⟨Z⟩| %.4f",
            row["condition"],
            row["sr"],
            row["changed_actions"],
            row["mean_abs_z_error"],
        )
    return NoisyEval(tables, episodes, pd.DataFrame(rows, columns=list(NOISY_COLUMNS)), rates)
