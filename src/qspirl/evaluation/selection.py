"""Model selection (paper §III-C): the candidate a family reports, chosen on the validation seeds.

Keep the candidates whose validation success rate reaches the threshold; of those take the smallest
mean path length over successful episodes, ties broken by the higher SPL, then the smaller candidate
id. If none reaches the threshold, take the highest success rate (then the smallest path length,
the higher SPL, the smaller id) and say so: ``met_threshold`` is False and every table marks it.

With several training seeds the candidates are configs, not runs (:func:`select_run`): a config's
validation episodes of all its seeds are pooled, so its SR and SPL are the means over its seeds and
its PL the mean over all its successful episodes. One lucky seed cannot carry a config, and every
seed of the winner is then evaluated on the test seeds. With one seed this is the per-run rule.
``unit="run"`` instead lets every run compete on its own validation episodes, as the paper's search
(one run per configuration) would choose among seeds: the best single run is reported.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from typing import Any

import pandas as pd

from ..errors import ArtefactError
from . import metrics

#: Success rates this close below the threshold count as reaching it (95/100 in floating point).
TOLERANCE: float = 1e-9
#: Summary fields recorded for every candidate.
CANDIDATE_FIELDS: tuple[str, ...] = metrics.SUMMARY_KEYS
#: What competes in :func:`select_run`: configs (seeds pooled) or single runs.
UNITS: tuple[str, ...] = ("config", "run")
#: The seeds candidates are compared on (``selection.split``): the validation layouts, or the test
#: layouts the results are reported on (a switch that shows how much that choice flatters them).
SPLITS: tuple[str, ...] = ("validation", "test")
_RULE_TAIL: str = (
    "keep SR >= threshold; of those the smallest PL over successful episodes (ties: higher SPL, then id); "
    "if none reaches the threshold, the highest SR (then smallest PL, higher SPL, id)"
)
RULE: str = "per config, its validation episodes of every training seed pooled; " + _RULE_TAIL
RUN_RULE: str = "per training run, its own validation episodes; " + _RULE_TAIL
#: The derived hyperparameter :func:`hyperparameter_effects` adds where f_max and Δt are searched.
RATE: str = "f_max·dt"
#: The columns of a :func:`ranking` row that are not hyperparameters.
RANKING_COLUMNS: tuple[str, ...] = (
    "env", "agent", "rank", "config", "n_candidates", "passed", "selected", "paper_choice", *CANDIDATE_FIELDS,
)  # fmt: skip


def _pl(summary: Mapping[str, Any]) -> float:
    """Path length for ordering: an undefined PL (no success) sorts last."""
    value = summary["pl"]
    return math.inf if value is None or math.isnan(value) else float(value)


def _spl(summary: Mapping[str, Any]) -> float:
    """SPL for ordering (higher is better); undefined sorts last."""
    value = summary["spl"]
    return -math.inf if value is None or math.isnan(value) else float(value)


def _passing(summaries: Mapping[str, Mapping[str, Any]], threshold: float) -> list[str]:
    """The candidates whose SR reaches the threshold, sorted by id."""
    return sorted(cid for cid, s in summaries.items() if s["sr"] >= threshold - TOLERANCE)


def rank(summaries: Mapping[str, Mapping[str, Any]], threshold: float) -> list[str]:
    """Candidate ids in the selection rule's order, the winner first: those reaching the threshold by
    (PL, −SPL, id), then the others by (−SR, PL, −SPL, id)."""
    passing = set(_passing(summaries, threshold))

    def key(cid: str) -> tuple[Any, ...]:
        summary = summaries[cid]
        return (cid not in passing, 0.0 if cid in passing else -summary["sr"], _pl(summary), -_spl(summary), cid)

    return sorted(summaries, key=key)


def select_candidate(summaries: Mapping[str, Mapping[str, Any]], threshold: float) -> dict[str, Any]:
    """Apply the selection rule (paper §III-C) to candidate id → validation summary (``metrics.summarize``)."""
    if not summaries:
        raise ValueError("select_candidate needs at least one candidate; train one and validate it first")
    passing = _passing(summaries, threshold)
    return {
        "winner": rank(summaries, threshold)[0],
        "threshold": threshold,
        "met_threshold": bool(passing),
        "below_threshold": not passing,
        "passing": passing,
        "rule": RULE,
        "candidates": _recorded(summaries),
    }


def _recorded(summaries: Mapping[str, Mapping[str, Any]]) -> dict[str, dict[str, Any]]:
    """The summary fields of every candidate, JSON-friendly, by id."""
    return {cid: {field: _plain(summaries[cid].get(field)) for field in CANDIDATE_FIELDS} for cid in sorted(summaries)}


def select_from_episodes(episodes: Mapping[str, pd.DataFrame], threshold: float) -> dict[str, Any]:
    """Summarise each candidate's validation episodes, then :func:`select_candidate`."""
    return select_candidate({cid: metrics.summarize(frame) for cid, frame in episodes.items()}, threshold)


def _plain(value: Any) -> Any:
    """JSON-friendly number: NaN becomes None."""
    if isinstance(value, float) and math.isnan(value):
        return None
    return value


def run_id(config: str, seed: int) -> str:
    """Candidate id of one training run: its config id and training seed, e.g. 'act-relu/seed1'."""
    return f"{config}/seed{seed}"


def winner_file(
    selection: Mapping[str, Any], runs: Iterable[tuple[str, int]], files: Iterable[str], seed: int | None = None
) -> str:
    """The file of the selection's reported run among the candidates' ``files`` (aligned with ``runs``).

    ``seed`` picks the winning config's run of another training seed (the seed study's). The one
    lookup that the Q-table export, the training curves and the hardware run share.
    """
    by_run = {run_id(config, int(s)): path for (config, s), path in zip(runs, files, strict=True)}
    wanted = selection["winner"] if seed is None else run_id(selection["config"], seed)
    if wanted not in by_run:
        raise ArtefactError(f"run {wanted} is not among the candidates {sorted(by_run)}; rerun the select rule")
    return by_run[wanted]


def pooled_by_config(episodes: Mapping[tuple[str, int], pd.DataFrame]) -> dict[str, pd.DataFrame]:
    """Config id → its validation episodes of every training seed in one frame, seeds in the given order."""
    grouped: dict[str, list[pd.DataFrame]] = {}
    for (config, _), frame in episodes.items():
        grouped.setdefault(config, []).append(frame)
    return {config: pd.concat(frames, ignore_index=True) for config, frames in grouped.items()}


def select_run(
    env: int,
    agent: str,
    episodes: Mapping[tuple[str, int], pd.DataFrame],
    hparams: Mapping[str, Mapping[str, Any]],
    threshold: float,
    unit: str = "config",
) -> dict[str, Any]:
    """The selection record of one env × agent: the winning config, the run it reports, every candidate.

    ``episodes`` maps (config id, training seed) to that run's validation episodes. With ``unit``
    "config" the rule compares configs on their pooled episodes (:func:`pooled_by_config`) and the
    reported run is the first of the winner's seeds in the order of ``episodes``; with "run" every
    run competes alone and the best one is reported. ``configs`` records the pooled summaries,
    ``passing`` the candidates that reached the threshold, ``config`` and ``seeds`` the winning
    config and all its training seeds, ``seed`` and ``winner`` the reported run, and
    ``candidates`` every run's own summary.
    """
    if unit not in UNITS:
        raise ValueError(f"selection unit {unit!r} is unknown; choose one of {', '.join(UNITS)}")
    pooled = select_from_episodes(pooled_by_config(episodes), threshold)
    runs = {run_id(c, seed): metrics.summarize(frame) for (c, seed), frame in episodes.items()}
    if unit == "config":
        record, config = pooled, pooled["winner"]
        seed = next(int(s) for c, s in episodes if c == config)
    else:
        record = {**select_candidate(runs, threshold), "rule": RUN_RULE}
        config, seed = next((c, int(s)) for c, s in episodes if run_id(c, s) == record["winner"])
    seeds = [int(s) for c, s in episodes if c == config]
    return {
        "env": int(env),
        "agent": agent,
        "config": config,
        "seed": seed,
        "seeds": seeds,
        "unit": unit,
        "hparams": dict(hparams[config]),
        **record,
        "winner": run_id(config, seed),
        "configs": pooled["candidates"],
        "candidates": _recorded(runs),
    }


def ranking(
    selection: Mapping[str, Any], hparams: Mapping[str, Mapping[str, Any]], paper_choice: str | None = None
) -> pd.DataFrame:
    """Every candidate config of one env × agent in the selection rule's order (:func:`rank`) on its
    validation summary (pooled over training seeds), one row each with its hyperparameters.

    ``selected`` marks the config the selection reports, ``paper_choice`` the config of the paper's
    selected hyperparameters (none when the search lacks it): where the paper's pick ranks among the
    candidates, and how far from the threshold it is, is what a search shows about its rule.
    """
    configs, threshold = selection["configs"], selection["threshold"]
    passing = set(_passing(configs, threshold))
    rows = [
        {
            "env": int(selection["env"]),
            "agent": selection["agent"],
            "rank": position,
            "config": cid,
            "n_candidates": len(configs),
            "passed": cid in passing,
            "selected": cid == selection["config"],
            "paper_choice": cid == paper_choice,
            **{name: math.nan if configs[cid][name] is None else configs[cid][name] for name in CANDIDATE_FIELDS},
            **hparams.get(cid, {}),
        }
        for position, cid in enumerate(rank(configs, threshold), start=1)
    ]
    return pd.DataFrame(rows)


def hyperparameter_effects(table: pd.DataFrame) -> pd.DataFrame:
    """Of a :func:`ranking` table, each searched env × agent's hyperparameters one value at a time:
    over the configs with that value, their number, mean validation SR, how many reached the
    threshold and the best rank. ``spread``, the range of the mean SR over a hyperparameter's values,
    orders each env × agent's hyperparameters, the one the validation SR depends on most first.
    Where f_max and Δt are searched, their product (:data:`RATE`) is taken as one more: the encoder's
    spike probability depends on it alone, and with the ``norse`` neuron the whole run does."""
    if {"f_max", "dt"} <= set(table.columns):
        table = table.assign(**{RATE: table["f_max"] * table["dt"]})
    hparams = [name for name in table.columns if name not in RANKING_COLUMNS]
    frames = []
    for (env, agent), group in table.groupby(["env", "agent"], sort=False):
        if len(group) < 2:
            continue
        varied = [name for name in hparams if group[name].nunique() > 1]
        per_name = [_effect(group, name).assign(env=int(env), agent=agent) for name in varied]
        frames += sorted(per_name, key=lambda frame: (-frame["spread"].iloc[0], frame["hyperparameter"].iloc[0]))
    columns = ["env", "agent", "hyperparameter", "value", "configs", "sr", "passed", "best_rank", "spread"]
    return pd.concat(frames, ignore_index=True)[columns] if frames else pd.DataFrame(columns=columns)


def _effect(group: pd.DataFrame, name: str) -> pd.DataFrame:
    """One env × agent's configs grouped by the value of hyperparameter ``name`` (values in order)."""
    by_value = group.groupby(name).agg(
        configs=("config", "size"), sr=("sr", "mean"), passed=("passed", "sum"), best_rank=("rank", "min")
    )
    spread = float(by_value["sr"].max() - by_value["sr"].min())
    return by_value.reset_index(names="value").assign(hyperparameter=name, spread=spread)


def search_outcomes(table: pd.DataFrame) -> list[dict[str, Any]]:
    """Of a :func:`ranking` table, each env × agent that searched (more than one candidate): its
    ``env``, ``agent``, number of ``configs`` and of those that ``passed``, the ``selected`` config's
    row and the ``paper`` configuration's (None when the search lacks it)."""
    outcomes = []
    for (env, agent), group in table.groupby(["env", "agent"], sort=False):
        if len(group) < 2:
            continue
        paper = group[group["paper_choice"]]
        outcomes.append({
            "env": int(env),
            "agent": agent,
            "configs": len(group),
            "passed": int(group["passed"].sum()),
            "selected": group[group["selected"]].iloc[0],
            "paper": paper.iloc[0] if len(paper) else None,
        })  # fmt: skip
    return outcomes
