"""Seed intervals, McNemar, the paired bootstrap and the comparison tables, on hand-checked numbers."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats as scipy_stats

from qspirl.errors import ArtefactError, ConfigError
from qspirl.evaluation.metrics import summarize
from qspirl.evaluation.stats import (
    COMPARISON_COLUMNS,
    SEED_METRICS_COLUMNS,
    compare_agents,
    mcnemar,
    of_seed_protocol,
    paired_bootstrap,
    seed_interval,
    seed_metrics,
    seed_summary,
)

T_975_4 = 2.7764451051977987  # t_{0.975, 4}, from tables
T_975_1 = 12.706204736174696  # t_{0.975, 1}
FIVE = [0.9, 0.92, 0.94, 0.96, 0.98]  # mean 0.94, s = sqrt(0.001), se = sqrt(0.001 / 5)


# ----------------------------------------------------------------------------------------------
# seed_interval
# ----------------------------------------------------------------------------------------------


def test_t_interval_by_hand():
    half = T_975_4 * math.sqrt(0.001) / math.sqrt(5)  # 0.039264
    mean, low, high = seed_interval(FIVE)
    assert mean == pytest.approx(0.94)
    assert (low, high) == pytest.approx((0.94 - half, 0.94 + half), abs=1e-12)
    assert (low, high) == pytest.approx((0.900736, 0.979264), abs=1e-6)


def test_t_interval_of_two_values():
    # [0, 2]: mean 1, s = sqrt(2), se = 1.
    assert seed_interval([0.0, 2.0]) == pytest.approx((1.0, 1.0 - T_975_1, 1.0 + T_975_1))


def test_one_value_has_no_interval_and_nan_values_are_left_out():
    mean, low, high = seed_interval([0.5])
    assert mean == 0.5 and math.isnan(low) and math.isnan(high)
    assert all(math.isnan(x) for x in seed_interval([]))
    assert seed_interval([0.0, math.nan, 2.0]) == pytest.approx(seed_interval([0.0, 2.0]))


def test_bootstrap_interval_of_two_values():
    # Resampled means of [0, 2] are 0, 1 or 2 with chances 1/4, 1/2, 1/4: the 95% interval is [0, 2].
    assert seed_interval([0.0, 2.0], method="bootstrap", rng=1) == (1.0, 0.0, 2.0)


def test_bootstrap_is_seeded_and_narrower_than_t_for_five_seeds():
    first = seed_interval(FIVE, method="bootstrap", rng=np.random.default_rng(7), n_resamples=2000)
    again = seed_interval(FIVE, method="bootstrap", rng=np.random.default_rng(7), n_resamples=2000)
    assert first == again
    _, t_low, t_high = seed_interval(FIVE)
    assert first[2] - first[1] < t_high - t_low


def test_bootstrap_needs_a_seed_and_methods_are_checked():
    with pytest.raises(ConfigError, match="rng="):
        seed_interval(FIVE, method="bootstrap")
    with pytest.raises(ConfigError, match="unknown"):
        seed_interval(FIVE, method="jackknife")
    with pytest.raises(ConfigError, match="strictly between"):
        seed_interval(FIVE, confidence=95)


# ----------------------------------------------------------------------------------------------
# mcnemar
# ----------------------------------------------------------------------------------------------


def pairs(b: int, c: int, both: int = 0, neither: int = 0) -> tuple[list[bool], list[bool]]:
    """Paired successes with b (A only), c (B only), both and neither episodes."""
    a = [True] * b + [False] * c + [True] * both + [False] * neither
    other = [False] * b + [True] * c + [True] * both + [False] * neither
    return a, other


def statsmodels_exact(b: int, c: int) -> float:
    """statsmodels' mcnemar(exact=True): min(1, 2 * BinomCDF(min(b, c); b + c, 1/2)), by hand."""
    n = b + c
    return min(1.0, 2.0 * sum(math.comb(n, k) for k in range(min(b, c) + 1)) / 2**n)


def test_mcnemar_by_hand():
    # b = 8, c = 2: 2 * (C(10,0) + C(10,1) + C(10,2)) / 2^10 = 2 * 56 / 1024 = 0.109375.
    result = mcnemar(*pairs(8, 2, both=50, neither=40))
    assert (result.b, result.c, result.n) == (8, 2, 100)
    assert result.p == pytest.approx(0.109375, abs=1e-12)
    assert mcnemar(*pairs(5, 0, both=3)).p == pytest.approx(0.0625)  # 2 / 2^5


def test_mcnemar_without_discordant_pairs():
    result = mcnemar(*pairs(0, 0, both=10, neither=3))
    assert (result.b, result.c, result.p) == (0, 0, 1.0)


@settings(max_examples=60, deadline=None)
@given(st.integers(0, 40), st.integers(0, 40), st.integers(0, 20))
def test_mcnemar_matches_the_statsmodels_formula(b, c, both):
    result = mcnemar(*pairs(b, c, both=both))
    assert (result.b, result.c) == (b, c)
    assert result.p == pytest.approx(statsmodels_exact(b, c) if b + c else 1.0, rel=1e-9)


def test_mcnemar_checks_its_input():
    with pytest.raises(ValueError, match="equally long"):
        mcnemar([1, 0], [1])
    with pytest.raises(ValueError, match="0/1"):
        mcnemar([1, 2], [1, 0])


# ----------------------------------------------------------------------------------------------
# paired_bootstrap
# ----------------------------------------------------------------------------------------------


def test_paired_bootstrap_of_identical_samples():
    assert paired_bootstrap([0.3, 0.5, 0.7], [0.3, 0.5, 0.7], 500, rng=0) == (0.0, 0.0, 0.0, 1.0)


def test_paired_bootstrap_of_a_constant_difference():
    result = paired_bootstrap([1.0] * 5, [0.0] * 5, 999, rng=0)
    assert result[:3] == pytest.approx((1.0, 1.0, 1.0))
    assert result.p == pytest.approx(1 / 1000)


def test_paired_bootstrap_of_two_pairs_by_hand():
    # Differences [0, 2]: resampled means 0, 1, 2 (1/4, 1/2, 1/4); recentred, |m* - 1| >= 1 half the time.
    result = paired_bootstrap([0.0, 2.0], [0.0, 0.0], 10_000, rng=3)
    assert (result.difference, result.low, result.high) == (1.0, 0.0, 2.0)
    assert result.p == pytest.approx(0.5, abs=0.02)


def test_paired_bootstrap_agrees_with_the_normal_approximation():
    rng = np.random.default_rng(11)
    b = rng.normal(0.5, 1.0, 400)
    a = b + rng.normal(0.12, 1.0, 400)
    result = paired_bootstrap(a, b, 4000, rng=5)
    d = a - b
    se = d.std(ddof=1) / math.sqrt(d.size)
    assert result.difference == pytest.approx(d.mean())
    assert (result.low, result.high) == pytest.approx((d.mean() - 1.96 * se, d.mean() + 1.96 * se), abs=0.2 * se)
    assert result.p == pytest.approx(scipy_stats.ttest_rel(a, b).pvalue, abs=0.02)


def test_paired_bootstrap_is_seeded_and_needs_a_seed():
    a, b = [0.1, 0.9, 0.4, 0.6], [0.2, 0.5, 0.4, 0.1]
    assert paired_bootstrap(a, b, 300, rng=9) == paired_bootstrap(a, b, 300, rng=np.random.default_rng(9))
    with pytest.raises(ConfigError, match="rng="):
        paired_bootstrap(a, b)
    with pytest.raises(ValueError, match="equally long"):
        paired_bootstrap(a, b[:3], rng=0)


# ----------------------------------------------------------------------------------------------
# compare_agents
# ----------------------------------------------------------------------------------------------


def frame(successes: list[int], spl_per_success: float, seeds: range | None = None) -> pd.DataFrame:
    """A per-episode frame: test seeds 2000.., success, spl = success * spl_per_success."""
    seeds = range(2000, 2000 + len(successes)) if seeds is None else seeds
    return pd.DataFrame({
        "seed": list(seeds), "success": [bool(s) for s in successes],
        "spl": [s * spl_per_success for s in successes], "path_length": 10.0, "turn_rate": 0.2,
    })  # fmt: skip


def two_seed_frames() -> dict:
    """QSNN and SNN on env 20, training seeds 0 and 1, ten test seeds each.

    Seed 0: QSNN 10/10, SNN 8/10 (b = 2, c = 0). Seed 1: both 9/10, one discordant pair each way.
    """
    return {
        (20, "qsnn", 0): frame([1] * 10, 0.8),
        (20, "snn", 0): frame([1] * 8 + [0] * 2, 0.5),
        (20, "qsnn", 1): frame([1, 0] + [1] * 8, 0.8),
        (20, "snn", 1): frame([0, 1] + [1] * 8, 0.5),
    }


def test_compare_agents_by_hand():
    table = compare_agents(two_seed_frames(), n_resamples=2000)
    assert list(table.columns) == list(COMPARISON_COLUMNS)
    assert len(table) == 2  # only QSNN vs SNN has both agents
    sr = table[table["metric"] == "sr"].iloc[0]
    assert (sr["agent_a"], sr["agent_b"], sr["n_seeds"], sr["n_pairs"]) == ("qsnn", "snn", 2, 20)
    assert (sr["a"], sr["b"], sr["delta"]) == pytest.approx((0.95, 0.85, 0.1))
    # Per-seed deltas [0.2, 0.0]: mean 0.1, s = sqrt(0.02), se = 0.1.
    assert (sr["seed_low"], sr["seed_high"]) == pytest.approx((0.1 - 0.1 * T_975_1, 0.1 + 0.1 * T_975_1))
    # Pooled: b = 3, c = 1, p = 2 * (1 + 4) / 16.
    assert (sr["discordant_a"], sr["discordant_b"], sr["test"]) == (3, 1, "mcnemar")
    assert sr["p"] == pytest.approx(0.625)
    assert sr["episode_low"] <= sr["delta"] <= sr["episode_high"]
    spl = table[table["metric"] == "spl"].iloc[0]
    # Seed 0: 0.8 - 0.4 = 0.4; seed 1: 0.72 - 0.45 = 0.27.
    assert spl["delta"] == pytest.approx(0.335)
    assert spl["test"] == "paired bootstrap" and 0 < spl["p"] <= 1
    assert pd.isna(spl["discordant_a"])
    as_text = {(str(env), agent, str(s)): f for (env, agent, s), f in two_seed_frames().items()}
    pd.testing.assert_frame_equal(compare_agents(as_text, n_resamples=2000), table)


def test_compare_agents_with_one_seed_has_no_seed_interval_and_rows_are_independent():
    frames = {key: value for key, value in two_seed_frames().items() if key[2] == 0}
    frames[(20, "mlp", 0)] = frame([1] * 5 + [0] * 5, 0.6)
    frames[(20, "qmlp", 0)] = frame([1] * 6 + [0] * 4, 0.6)
    table = compare_agents(frames, n_resamples=500)
    assert [tuple(p) for p in table[["agent_a", "agent_b"]].drop_duplicates().to_numpy()] == [
        ("qsnn", "mlp"), ("qsnn", "snn"), ("qsnn", "qmlp"), ("qmlp", "mlp"),
    ]  # fmt: skip
    assert table["seed_low"].isna().all()
    alone = compare_agents(frames, pairs=[("qmlp", "mlp")], n_resamples=500)
    pd.testing.assert_frame_equal(alone, table.iloc[-2:].reset_index(drop=True))


def test_compare_agents_errors_name_the_problem():
    frames = two_seed_frames()
    with pytest.raises(ArtefactError, match="share no training seed"):
        compare_agents({(20, "qsnn", 0): frames[(20, "qsnn", 0)], (20, "snn", 1): frames[(20, "snn", 1)]})
    with pytest.raises(ArtefactError, match="share no test seed"):
        compare_agents({(20, "qsnn", 0): frame([1] * 3, 0.8), (20, "snn", 0): frame([1] * 3, 0.5, range(3))})
    no_spl = {(20, "qsnn", 0): frames[(20, "qsnn", 0)].drop(columns="spl"), (20, "snn", 0): frames[(20, "snn", 0)]}
    with pytest.raises(ArtefactError, match="lacks column"):
        compare_agents(no_spl)


# ----------------------------------------------------------------------------------------------
# seed_summary
# ----------------------------------------------------------------------------------------------


def per_seed() -> pd.DataFrame:
    """Five unmasked QSNN seeds, one SNN and one MLP seed, and two masked QSNN seeds (last)."""
    unmasked = {"protocol": "unmasked"}
    rows = [
        {"env": 20, "agent": "qsnn", **unmasked, "train_seed": s, "sr": sr, "spl": 0.8, "pl": pl, "tr": 0.2}
        for s, sr, pl in zip(range(5), FIVE, [10.0, 12.0, math.nan, 14.0, 16.0], strict=True)
    ]
    rows.append({"env": 20, "agent": "snn", **unmasked, "train_seed": 0, "sr": 0.5, "spl": 0.4, "pl": 11.0, "tr": 0.3})
    rows.append({"env": 10, "agent": "mlp", **unmasked, "train_seed": 0, "sr": 0.1, "spl": 0.1, "pl": 9.0, "tr": 0.1})
    rows += [
        {"env": 20, "agent": "qsnn", "protocol": "masked", "train_seed": s, "sr": 1.0, "spl": 0.9, "pl": 9.0, "tr": 0.1}
        for s in (3, 4)
    ]
    return pd.DataFrame(rows)


def test_seed_summary_by_hand():
    table = seed_summary(per_seed())
    keys = list(zip(table["env"], table["agent"], table["protocol"], strict=True))
    assert keys == [(10, "mlp", "unmasked"), (20, "qsnn", "unmasked"), (20, "snn", "unmasked"), (20, "qsnn", "masked")]
    masked = table.iloc[3]
    assert masked["n_seeds"] == 2 and masked["sr_mean"] == 1.0 and masked["sr_low"] == masked["sr_high"] == 1.0
    qsnn = table.iloc[1]
    assert qsnn["n_seeds"] == 5 and qsnn["sr_n"] == 5 and qsnn["pl_n"] == 4
    assert (qsnn["sr_mean"], qsnn["sr_low"], qsnn["sr_high"]) == pytest.approx((0.94, 0.900736, 0.979264), abs=1e-6)
    assert qsnn["sr_se"] == pytest.approx(math.sqrt(0.001 / 5)) and qsnn["pl_se"] == pytest.approx(
        math.sqrt(20 / 3) / 2
    )
    assert (qsnn["spl_low"], qsnn["spl_high"]) == pytest.approx((0.8, 0.8))
    # PL over [10, 12, 14, 16]: mean 13, s = sqrt(20 / 3), t_{0.975,3} = 3.182446.
    half = 3.182446305284263 * math.sqrt(20 / 3) / 2
    assert (qsnn["pl_mean"], qsnn["pl_low"], qsnn["pl_high"]) == pytest.approx((13.0, 13 - half, 13 + half))
    snn = table.iloc[2]
    assert snn["sr_mean"] == 0.5 and math.isnan(snn["sr_low"]) and math.isnan(snn["sr_se"]) and snn["n_seeds"] == 1


def test_seed_summary_checks_its_input():
    with pytest.raises(ArtefactError, match="lack column"):
        seed_summary(per_seed().drop(columns="tr"))
    doubled = pd.concat([per_seed(), per_seed().iloc[:1]])
    with pytest.raises(ArtefactError, match="twice"):
        seed_summary(doubled)
    with pytest.raises(ArtefactError, match="protocol"):
        seed_summary(per_seed().drop(columns="protocol"))


def test_of_seed_protocol_picks_one_protocol_and_names_an_older_table():
    table = per_seed()
    assert of_seed_protocol(table, "masked", "per-seed table")["train_seed"].tolist() == [3, 4]
    assert len(of_seed_protocol(table, "unmasked", "per-seed table")) == 7
    with pytest.raises(ArtefactError, match="seed summary has no protocol column.*rerun the seed_summary rule"):
        of_seed_protocol(table.drop(columns="protocol"), "masked", "seed summary")
    with pytest.raises(ArtefactError, match="holds no masked rows"):
        of_seed_protocol(table[table["protocol"] == "unmasked"], "masked", "seed summary")


def both_protocols(unmasked: pd.DataFrame, masked: pd.DataFrame) -> pd.DataFrame:
    """An evaluation frame as the evaluate rules write it: each protocol's episodes, a protocol column."""
    return pd.concat([unmasked.assign(protocol="unmasked"), masked.assign(protocol="masked")], ignore_index=True)


def test_seed_metrics_summarise_each_model_under_each_protocol_and_feed_the_summary():
    frames = {(40, "snn", 1): both_protocols(frame([1, 0], 0.5), frame([1, 1], 0.5)),
              (20, "qsnn", 2): both_protocols(frame([1, 1, 0, 0], 0.8), frame([1, 1, 1, 0], 0.8)),
              (20, "qsnn", 1): both_protocols(frame([1] * 4, 0.8), frame([1] * 4, 0.8))}  # fmt: skip
    for episodes in frames.values():
        episodes["shortest_path_length"] = 8.0
    table = seed_metrics(frames)
    assert list(table.columns) == list(SEED_METRICS_COLUMNS)
    keys = list(zip(table["env"], table["agent"], table["protocol"], table["train_seed"], strict=False))
    assert keys == [(20, "qsnn", "unmasked", 2), (20, "qsnn", "masked", 2), (20, "qsnn", "unmasked", 1),
                    (20, "qsnn", "masked", 1), (40, "snn", "unmasked", 1), (40, "snn", "masked", 1)]  # fmt: skip
    assert table.iloc[0]["sr"] == 0.5 and table.iloc[1]["sr"] == 0.75 and table.iloc[0]["n_episodes"] == 4
    masked_snn = frames[(40, "snn", 1)].query("protocol == 'masked'")
    assert table.iloc[5]["spl"] == pytest.approx(summarize(masked_snn)["spl"]) and table.iloc[5]["sr"] == 1.0
    summary = seed_summary(table)
    assert summary["protocol"].tolist() == ["unmasked", "masked", "unmasked", "masked"]
    assert summary.iloc[0]["n_seeds"] == 2 and summary.iloc[0]["sr_mean"] == pytest.approx(0.75)
    assert summary.iloc[1]["sr_mean"] == pytest.approx(0.875)
