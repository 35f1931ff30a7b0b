"""Statistics across training seeds and between agents: intervals, paired tests, comparison tables.

Two sources of variation are kept apart. *Test-episode* noise: which layouts the 100 test seeds
happen to draw; the per-episode SE of the main table and the paired tests here (McNemar for
success, a paired bootstrap for SPL, both paired by test seed) measure it, conditional on the
trained networks. *Training* noise: which network a training seed happens to produce; the
intervals across training seeds measure it, and only they speak to "method A beats method B" rather
than "this trained A beats this trained B". Every random draw takes an explicit seed.
"""

from __future__ import annotations

import math
import zlib
from collections.abc import Iterable, Mapping, Sequence
from typing import Literal, NamedTuple

import numpy as np
import pandas as pd
from scipy import stats as scipy_stats

from ..constants import PROTOCOLS
from ..errors import ArtefactError, ConfigError
from . import metrics

#: Confidence level of every interval here unless a caller asks for another.
CONFIDENCE: float = 0.95
#: Metrics of a per-seed metrics frame that :func:`seed_summary` summarizes.
SEED_METRICS: tuple[str, ...] = ("sr", "spl", "pl", "tr")
#: Columns of :func:`seed_metrics`: a model's test summary (as ``metrics.summarize``) per training seed
#: and greedy protocol.
SEED_METRICS_COLUMNS: tuple[str, ...] = ("env", "agent", "protocol", "train_seed", *metrics.SUMMARY_KEYS)
#: What identifies one row of :func:`seed_summary` (and, with ``train_seed``, of :func:`seed_metrics`).
SEED_KEYS: tuple[str, ...] = ("env", "agent", "protocol")
#: Agent pairs (a, b) compared by default, each as a - b: the QSNN against every other agent, then
#: the QMLP against the MLP (the QSNN against the SNN is among the first).
DEFAULT_PAIRS: tuple[tuple[str, str], ...] = (
    ("qsnn", "qtable"),
    ("qsnn", "mlp"),
    ("qsnn", "snn"),
    ("qsnn", "qmlp"),
    ("qmlp", "mlp"),
)
#: Columns of an agent-comparison table, in order.
COMPARISON_COLUMNS: tuple[str, ...] = (
    "env",
    "agent_a",
    "agent_b",
    "metric",
    "n_seeds",
    "n_pairs",
    "a",
    "b",
    "delta",
    "seed_low",
    "seed_high",
    "episode_low",
    "episode_high",
    "test",
    "p",
    "discordant_a",
    "discordant_b",
)
#: Per-episode columns :func:`compare_agents` needs (as qspirl.evaluation.evaluate writes them).
PAIRED_COLUMNS: tuple[str, ...] = ("seed", "success", "spl")
#: Resamples drawn per batch, to bound memory (a batch is _CHUNK x n indices).
_CHUNK: int = 1000

RandomState = np.random.Generator | int


class McNemarResult(NamedTuple):
    """Exact McNemar test: b = only A succeeded, c = only B succeeded, two-sided p, pairs n."""

    b: int
    c: int
    p: float
    n: int


class BootstrapResult(NamedTuple):
    """Paired bootstrap: mean difference a - b, its percentile interval, two-sided p."""

    difference: float
    low: float
    high: float
    p: float


def _generator(rng: RandomState | None, what: str) -> np.random.Generator:
    """A numpy Generator from a Generator or an int seed; a missing seed is an error, never a default."""
    if rng is None:
        raise ConfigError(f"{what} draws random resamples; pass rng= a numpy Generator or an int seed")
    return rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)


def _check_confidence(confidence: float) -> None:
    """Confidence levels lie strictly between 0 and 1."""
    if not 0.0 < confidence < 1.0:
        raise ConfigError(f"confidence={confidence} must lie strictly between 0 and 1, e.g. 0.95")


def _resampled_means(values: np.ndarray, n_resamples: int, rng: np.random.Generator) -> np.ndarray:
    """Means of ``n_resamples`` resamples with replacement of ``values``, drawn in chunks."""
    n = values.size
    means = np.empty(n_resamples)
    for start in range(0, n_resamples, _CHUNK):
        stop = min(start + _CHUNK, n_resamples)
        means[start:stop] = values[rng.integers(0, n, size=(stop - start, n))].mean(axis=1)
    return means


def _percentiles(means: np.ndarray, confidence: float) -> tuple[float, float]:
    """The central ``confidence`` percentile interval of bootstrap means."""
    tail = 100.0 * (1.0 - confidence) / 2.0
    low, high = np.percentile(means, [tail, 100.0 - tail])
    return float(low), float(high)


def seed_interval(
    values: Iterable[float],
    confidence: float = CONFIDENCE,
    method: Literal["t", "bootstrap"] = "t",
    rng: RandomState | None = None,
    n_resamples: int = 10_000,
) -> tuple[float, float, float]:
    """(mean, low, high) of a metric across training seeds; NaN values (undefined metrics) are left out.

    The default is the Student t-interval, mean ± t_{(1+c)/2, n-1} · s / sqrt(n): with the few seeds
    a study affords (five by default) it is the honest choice, since it widens for small n, while a
    percentile bootstrap over five values can only reshuffle them and is far too narrow.
    ``method="bootstrap"`` (percentile bootstrap of the mean, needs ``rng``) is there for many
    seeds. One value gives (value, nan, nan), no value (nan, nan, nan).
    """
    _check_confidence(confidence)
    array = np.asarray(list(values), dtype=float)
    array = array[~np.isnan(array)]
    if array.size == 0:
        return math.nan, math.nan, math.nan
    mean = float(array.mean())
    if array.size == 1:
        return mean, math.nan, math.nan
    if method == "t":
        half = scipy_stats.t.ppf((1.0 + confidence) / 2.0, array.size - 1) * array.std(ddof=1) / math.sqrt(array.size)
        return mean, mean - float(half), mean + float(half)
    if method == "bootstrap":
        means = _resampled_means(array, n_resamples, _generator(rng, "seed_interval(method='bootstrap')"))
        return (mean, *_percentiles(means, confidence))
    raise ConfigError(f"method={method!r} is unknown; choose 't' or 'bootstrap'")


def _paired(a: Iterable[float], b: Iterable[float], what: str) -> tuple[np.ndarray, np.ndarray]:
    """Two equally long 1-D float arrays, paired by position."""
    x, y = np.asarray(list(a), dtype=float), np.asarray(list(b), dtype=float)
    if x.ndim != 1 or x.shape != y.shape:
        raise ValueError(
            f"{what} needs two equally long 1-D sequences paired by test seed; got shapes {x.shape} and {y.shape}"
        )
    return x, y


def mcnemar(success_a: Iterable[bool], success_b: Iterable[bool]) -> McNemarResult:
    """Exact McNemar test of paired successes: two-sided binomial test of b against b + c at 1/2.

    Only discordant pairs count: b episodes where A succeeded and B failed, c the reverse. With no
    discordant pair the agents cannot be told apart and p = 1.
    """
    x, y = _paired(success_a, success_b, "mcnemar")
    if not np.isin(x, (0.0, 1.0)).all() or not np.isin(y, (0.0, 1.0)).all():
        raise ValueError("mcnemar needs successes as booleans or 0/1 values")
    b, c = int(np.sum((x == 1) & (y == 0))), int(np.sum((x == 0) & (y == 1)))
    p = 1.0 if b + c == 0 else float(scipy_stats.binomtest(b, b + c, 0.5).pvalue)
    return McNemarResult(b=b, c=c, p=p, n=int(x.size))


def paired_bootstrap(
    a: Iterable[float],
    b: Iterable[float],
    n_resamples: int = 10_000,
    rng: RandomState | None = None,
    confidence: float = CONFIDENCE,
) -> BootstrapResult:
    """Mean of a - b over pairs, percentile interval and two-sided p from resampling the pairs.

    The p-value compares the observed mean difference with the bootstrap means recentred on zero
    (the null of no difference): p = (1 + #{|m* - m| >= |m|}) / (1 + n_resamples), so it is never 0.
    """
    _check_confidence(confidence)
    x, y = _paired(a, b, "paired_bootstrap")
    if x.size == 0:
        return BootstrapResult(math.nan, math.nan, math.nan, math.nan)
    differences = x - y
    observed = float(differences.mean())
    means = _resampled_means(differences, n_resamples, _generator(rng, "paired_bootstrap"))
    extreme = int(np.sum(np.abs(means - observed) >= abs(observed)))
    return BootstrapResult(observed, *_percentiles(means, confidence), (1 + extreme) / (1 + n_resamples))


def _merged_episodes(frame_a: pd.DataFrame, frame_b: pd.DataFrame, where: str) -> pd.DataFrame:
    """Episodes of two agents joined on their shared test seeds (columns success_a, spl_a, ...)."""
    for frame in (frame_a, frame_b):
        missing = [column for column in PAIRED_COLUMNS if column not in frame.columns]
        if missing:
            raise ArtefactError(
                f"evaluation frame of {where} lacks column(s) {missing}; it needs {list(PAIRED_COLUMNS)} "
                "as qspirl.evaluation.evaluate writes them; re-run the evaluate rule"
            )
    columns = list(PAIRED_COLUMNS)
    try:
        merged = frame_a[columns].merge(frame_b[columns], on="seed", suffixes=("_a", "_b"), validate="one_to_one")
    except pd.errors.MergeError as error:
        raise ArtefactError(
            f"{where}: a test seed appears twice in one evaluation frame; re-run the evaluate rule"
        ) from error
    if merged.empty:
        raise ArtefactError(f"{where} share no test seed; evaluate both agents on the same test seeds")
    return merged


def _pair_rng(seed: int, env: int, agent_a: str, agent_b: str, metric: str) -> np.random.Generator:
    """A generator for one comparison row, independent of which other rows the table holds."""
    key = zlib.crc32(f"{agent_a}|{agent_b}|{metric}".encode())
    return np.random.default_rng(np.random.SeedSequence([int(seed), int(env), key]))


def _comparison_rows(
    env: int, agent_a: str, agent_b: str, merged: Mapping[int, pd.DataFrame], n_resamples: int, seed: int
) -> list[dict[str, object]]:
    """The SR and SPL rows of one env x pair from its per-training-seed merged episodes."""
    pooled = pd.concat(list(merged.values()), ignore_index=True)
    rows = []
    for metric, column in (("sr", "success"), ("spl", "spl")):
        per_seed_a = [float(frame[f"{column}_a"].astype(float).mean()) for frame in merged.values()]
        per_seed_b = [float(frame[f"{column}_b"].astype(float).mean()) for frame in merged.values()]
        deltas = np.subtract(per_seed_a, per_seed_b)
        _, seed_low, seed_high = seed_interval(deltas)
        values_a, values_b = pooled[f"{column}_a"].astype(float), pooled[f"{column}_b"].astype(float)
        boot = paired_bootstrap(values_a, values_b, n_resamples, _pair_rng(seed, env, agent_a, agent_b, metric))
        if metric == "sr":
            test = mcnemar(values_a, values_b)
            p, discordant = test.p, (test.b, test.c)
        else:
            p, discordant = boot.p, (pd.NA, pd.NA)
        rows.append(
            {
                "env": int(env),
                "agent_a": agent_a,
                "agent_b": agent_b,
                "metric": metric,
                "n_seeds": len(merged),
                "n_pairs": len(pooled),
                "a": float(np.mean(per_seed_a)),
                "b": float(np.mean(per_seed_b)),
                "delta": float(deltas.mean()),
                "seed_low": seed_low,
                "seed_high": seed_high,
                "episode_low": boot.low,
                "episode_high": boot.high,
                "test": "mcnemar" if metric == "sr" else "paired bootstrap",
                "p": p,
                "discordant_a": discordant[0],
                "discordant_b": discordant[1],
            }
        )
    return rows


def compare_agents(
    eval_frames: Mapping[tuple[int, str, int], pd.DataFrame],
    pairs: Sequence[tuple[str, str]] = DEFAULT_PAIRS,
    n_resamples: int = 10_000,
    seed: int = 0,
) -> pd.DataFrame:
    """Agent against agent per environment: ΔSR and ΔSPL (a - b) with intervals and paired tests.

    ``eval_frames`` maps (env, agent, training seed) to that model's per-episode evaluation frame.
    Two agents are paired on the training seeds they share and, within each, on shared test seeds.
    One row per env x pair x metric (sr, spl):

    - ``a``, ``b``, ``delta``: each training seed's mean over its shared test seeds, then the mean
      over training seeds (each seed weighs equally); positive ``delta`` means a is higher.
    - ``seed_low``/``seed_high``: 95% t-interval of the per-seed deltas (training noise; NaN for
      one training seed).
    - ``episode_low``/``episode_high``: 95% paired-bootstrap interval over the pooled
      (training seed, test seed) pairs (test-episode noise, conditional on the trained networks).
    - ``p``: exact McNemar on the pooled pairs for success (``discordant_a``/``_b`` are its b and
      c), paired-bootstrap p for SPL; both conditional on the trained networks.

    Pairs whose agents are not both evaluated in an env are left out. Resampling is seeded per row
    from ``seed``, env and pair, so a row does not depend on which other rows exist.
    """
    frames = {(int(env), str(agent), int(s)): frame for (env, agent, s), frame in eval_frames.items()}
    rows: list[dict[str, object]] = []
    for env in sorted({key[0] for key in frames}):
        for agent_a, agent_b in pairs:
            seeds_a = {s for e, agent, s in frames if e == env and agent == agent_a}
            seeds_b = {s for e, agent, s in frames if e == env and agent == agent_b}
            if not seeds_a or not seeds_b:
                continue
            shared = sorted(seeds_a & seeds_b)
            if not shared:
                raise ArtefactError(
                    f"env {env}: {agent_a} (training seeds {sorted(seeds_a)}) and {agent_b} "
                    f"(training seeds {sorted(seeds_b)}) share no training seed; train both on the same seeds"
                )
            merged = {
                s: _merged_episodes(
                    frames[(env, agent_a, s)],
                    frames[(env, agent_b, s)],
                    f"env {env}, training seed {s}: {agent_a} and {agent_b}",
                )
                for s in shared
            }
            rows.extend(_comparison_rows(env, agent_a, agent_b, merged, n_resamples, seed))
    table = pd.DataFrame(rows, columns=list(COMPARISON_COLUMNS))
    return table.astype({"discordant_a": "Int64", "discordant_b": "Int64"})


def seed_metrics(eval_frames: Mapping[tuple[int, str, int], pd.DataFrame]) -> pd.DataFrame:
    """One row per env x agent x greedy protocol x training seed: the
    :func:`qspirl.evaluation.metrics.summarize` of its test episodes under that protocol.

    Each frame holds both protocols' episodes (as the evaluate rules write them). The input of
    :func:`seed_summary`; rows come sorted by env, then in the order of ``eval_frames``, each model's
    protocols in :data:`qspirl.constants.PROTOCOLS` order.
    """
    rows = [
        {
            "env": int(env),
            "agent": str(agent),
            "protocol": protocol,
            "train_seed": int(seed),
            **metrics.summarize(metrics.of_protocol(frame, protocol)),
        }
        for (env, agent, seed), frame in eval_frames.items()
        for protocol in PROTOCOLS
    ]
    table = pd.DataFrame(rows, columns=list(SEED_METRICS_COLUMNS))
    return table.sort_values("env", kind="stable", ignore_index=True)


def seed_summary(per_seed_metrics: pd.DataFrame, confidence: float = CONFIDENCE) -> pd.DataFrame:
    """Per env x agent x protocol: n_seeds, and for SR, SPL, PL, TR the mean over seeds with its t-interval.

    Rows come by env ascending, then in the order their env x agent x protocol first appears in the input.

    Columns ``{m}_mean``, ``{m}_se`` (the standard error over seeds, s / sqrt(n); NaN for one seed),
    ``{m}_low``, ``{m}_high`` and ``{m}_n`` (seeds where m is defined: PL and TR are NaN for a seed
    without a successful episode and are left out of that interval).
    """
    required = [*SEED_KEYS, "train_seed", *SEED_METRICS]
    missing = [column for column in required if column not in per_seed_metrics.columns]
    if missing:
        raise ArtefactError(f"per-seed metrics lack column(s) {missing}; they need {required} (rerun seed_summary)")
    if per_seed_metrics.duplicated([*SEED_KEYS, "train_seed"]).any():
        raise ArtefactError(
            "per-seed metrics list an env x agent x protocol x train_seed twice; keep one row per model and protocol"
        )
    rows = []
    for (env, agent, protocol), group in per_seed_metrics.groupby(list(SEED_KEYS), sort=False):
        row: dict[str, object] = {
            "env": int(env),
            "agent": agent,
            "protocol": protocol,
            "n_seeds": int(group["train_seed"].nunique()),
        }
        for metric in SEED_METRICS:
            values = group[metric].to_numpy(dtype=float)
            mean, low, high = seed_interval(values, confidence)
            _, se = metrics.mean_se(values[~np.isnan(values)])
            row |= {f"{metric}_mean": mean, f"{metric}_se": se, f"{metric}_low": low, f"{metric}_high": high}
            row[f"{metric}_n"] = int(np.count_nonzero(~np.isnan(values)))
        rows.append(row)
    rows.sort(key=lambda row: row["env"])
    parts = ("mean", "se", "low", "high", "n")
    columns = [*SEED_KEYS, "n_seeds"] + [f"{metric}_{part}" for metric in SEED_METRICS for part in parts]
    return pd.DataFrame(rows, columns=columns)


def of_seed_protocol(table: pd.DataFrame, protocol: str, what: str) -> pd.DataFrame:
    """The rows of one protocol of a :func:`seed_metrics` or :func:`seed_summary` table (``what`` names it)."""
    return metrics.of_protocol(table, protocol, what, "the seed_summary rule")
