"""Model selection (SPEC §4): the candidate a family reports, chosen on the validation seeds.

Keep the candidates whose validation success rate reaches the threshold; of those take the smallest
mean path length over successful episodes, ties broken by the higher SPL, then the smaller candidate
id. If none reaches the threshold, take the highest success rate (then the smallest path length,
the higher SPL, the smaller id) and say so: ``met_threshold`` is False and every table marks it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import pandas as pd

from . import metrics

#: Success rates this close below the threshold count as reaching it (95/100 in floating point).
TOLERANCE: float = 1e-9
#: Summary fields recorded for every candidate.
CANDIDATE_FIELDS: tuple[str, ...] = (
    "sr",
    "sr_se",
    "spl",
    "spl_se",
    "pl",
    "pl_se",
    "tr",
    "tr_se",
    "n_episodes",
    "n_success",
)
RULE: str = (
    "keep SR >= threshold; of those the smallest PL over successful episodes (ties: higher SPL, then id); "
    "if none reaches the threshold, the highest SR (then smallest PL, higher SPL, id)"
)


def _pl(summary: Mapping[str, Any]) -> float:
    """Path length for ordering: an undefined PL (no success) sorts last."""
    value = summary["pl"]
    return math.inf if value is None or math.isnan(value) else float(value)


def _spl(summary: Mapping[str, Any]) -> float:
    """SPL for ordering (higher is better); undefined sorts last."""
    value = summary["spl"]
    return -math.inf if value is None or math.isnan(value) else float(value)


def select_candidate(summaries: Mapping[str, Mapping[str, Any]], threshold: float) -> dict[str, Any]:
    """Apply the SPEC §4 rule to candidate id → validation summary (``metrics.summarize`` output)."""
    if not summaries:
        raise ValueError("select_candidate needs at least one candidate; train one and validate it first")
    passing = [cid for cid, s in summaries.items() if s["sr"] >= threshold - TOLERANCE]
    if passing:
        winner = min(passing, key=lambda cid: (_pl(summaries[cid]), -_spl(summaries[cid]), cid))
    else:
        winner = min(
            summaries,
            key=lambda cid: (-summaries[cid]["sr"], _pl(summaries[cid]), -_spl(summaries[cid]), cid),
        )
    return {
        "winner": winner,
        "threshold": threshold,
        "met_threshold": bool(passing),
        "below_threshold": not passing,
        "passing": sorted(passing),
        "rule": RULE,
        "candidates": {
            cid: {field: _plain(summaries[cid].get(field)) for field in CANDIDATE_FIELDS} for cid in sorted(summaries)
        },
    }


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


def select_run(
    env: int,
    agent: str,
    episodes: Mapping[tuple[str, int], pd.DataFrame],
    hparams: Mapping[str, Mapping[str, Any]],
    threshold: float,
) -> dict[str, Any]:
    """The selection record of one env × agent: the winning run, its hyperparameters, every candidate."""
    by_id = {run_id(config, seed): frame for (config, seed), frame in episodes.items()}
    runs = {run_id(config, seed): (config, seed) for config, seed in episodes}
    record = select_from_episodes(by_id, threshold)
    config, seed = runs[record["winner"]]
    return {"env": int(env), "agent": agent, "config": config, "seed": int(seed),
            "hparams": dict(hparams[config]), **record}  # fmt: skip
