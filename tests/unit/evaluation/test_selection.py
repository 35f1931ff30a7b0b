"""Model selection (paper §III-C) on hand-made summaries and episode frames."""

from __future__ import annotations

import math

import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from qspirl.errors import ArtefactError
from qspirl.evaluation.selection import (
    RANKING_COLUMNS,
    RATE,
    hyperparameter_effects,
    pooled_by_config,
    rank,
    ranking,
    run_id,
    search_outcomes,
    select_candidate,
    select_from_episodes,
    select_run,
    winner_file,
)


def summary(sr: float, pl: float = math.nan, spl: float = 0.5) -> dict:
    return {"sr": sr, "sr_se": 0.0, "spl": spl, "spl_se": 0.0, "pl": pl, "pl_se": 0.0,
            "tr": 0.2, "tr_se": 0.0, "n_episodes": 100, "n_success": round(100 * sr)}  # fmt: skip


def episodes(successes: list[bool], lengths: list[float], shortest: float = 10.0) -> pd.DataFrame:
    """A validation frame with the columns metrics.summarize reads."""
    return pd.DataFrame({
        "success": successes,
        "path_length": lengths,
        "shortest_path_length": [shortest] * len(successes),
        "turn_rate": [0.25] * len(successes),
    })  # fmt: skip


def test_shortest_path_among_those_reaching_the_threshold():
    record = select_candidate(
        {"a": summary(0.99, pl=18.0), "b": summary(0.95, pl=17.0), "c": summary(0.90, pl=15.0)}, 0.95
    )
    assert record["winner"] == "b"  # c has the shortest paths but misses the threshold
    assert record["met_threshold"] is True and record["below_threshold"] is False
    assert record["passing"] == ["a", "b"] and record["threshold"] == 0.95
    assert set(record["candidates"]) == {"a", "b", "c"} and record["candidates"]["c"]["pl"] == 15.0


def test_ties_go_to_higher_spl_then_smaller_id():
    assert select_candidate({"a": summary(1.0, 17.0, spl=0.8), "b": summary(1.0, 17.0, spl=0.9)}, 0.95)["winner"] == "b"
    assert select_candidate({"b": summary(1.0, 17.0), "a": summary(1.0, 17.0)}, 0.95)["winner"] == "a"


def test_below_threshold_takes_the_highest_success_rate_then_shortest_path():
    record = select_candidate({"a": summary(0.5, 15.0), "b": summary(0.9, 20.0), "c": summary(0.9, 19.0)}, 0.95)
    assert record["winner"] == "c"
    assert record["met_threshold"] is False and record["below_threshold"] is True and record["passing"] == []


def test_a_candidate_without_success_has_no_path_length_and_sorts_last():
    record = select_candidate({"a": summary(0.0), "b": summary(0.0, spl=0.0), "c": summary(0.0)}, 0.95)
    assert record["winner"] == "a"  # SR, PL and SPL tie: the id decides
    assert record["candidates"]["a"]["pl"] is None  # NaN is written as JSON null
    assert select_candidate({"a": summary(1.0), "b": summary(1.0, 30.0)}, 1.0)["winner"] == "b"


def test_exactly_the_threshold_passes():
    frame = episodes([True] * 95 + [False] * 5, [20.0] * 100)
    other = episodes([True] * 100, [25.0] * 100)
    record = select_from_episodes({"95": frame, "100": other}, 0.95)
    assert record["candidates"]["95"]["sr"] == 0.95
    assert record["winner"] == "95" and record["passing"] == ["100", "95"]


def test_select_from_episodes_uses_path_length_of_successful_episodes_only():
    short_failures = episodes([True, True, False, False], [20.0, 20.0, 2.0, 2.0])
    long_successes = episodes([True, True, True, True], [19.0, 19.0, 19.0, 19.0])
    record = select_from_episodes({"x": short_failures, "y": long_successes}, 0.5)
    assert record["candidates"]["x"]["pl"] == 20.0 and record["candidates"]["x"]["sr"] == 0.5
    assert record["winner"] == "y"


def test_select_run_names_the_config_seed_and_hyperparameters():
    frames = {("act-relu", 1): episodes([True] * 4, [20.0] * 4), ("act-tanh", 1): episodes([True] * 4, [18.0] * 4)}
    hparams = {"act-relu": {"activation": "relu"}, "act-tanh": {"activation": "tanh"}}
    record = select_run(20, "mlp", frames, hparams, 0.95)
    assert record["winner"] == run_id("act-tanh", 1) == "act-tanh/seed1"
    assert (record["env"], record["agent"], record["config"], record["seed"]) == (20, "mlp", "act-tanh", 1)
    assert record["hparams"] == {"activation": "tanh"}


def test_a_config_is_chosen_on_its_seeds_pooled():
    # steady: SR 0.95 on both seeds at PL 18; lucky: SR 1.0 at PL 15 on seed 1 but 0.5 on seed 2.
    frames = {
        ("lucky", 1): episodes([True] * 20, [15.0] * 20),
        ("lucky", 2): episodes([True] * 10 + [False] * 10, [15.0] * 20),
        ("steady", 1): episodes([True] * 19 + [False], [18.0] * 20),
        ("steady", 2): episodes([True] * 19 + [False], [18.0] * 20),
    }
    record = select_run(20, "snn", frames, {"lucky": {"dt": 0.1}, "steady": {"dt": 0.2}}, 0.95)
    assert (record["config"], record["seed"], record["seeds"]) == ("steady", 1, [1, 2])
    assert record["winner"] == "steady/seed1"
    assert record["hparams"] == {"dt": 0.2} and record["passing"] == ["steady"] and record["met_threshold"]
    assert record["configs"]["lucky"]["sr"] == 0.75 and record["configs"]["lucky"]["n_episodes"] == 40
    assert record["configs"]["steady"]["pl"] == 18.0
    assert set(record["candidates"]) == {"lucky/seed1", "lucky/seed2", "steady/seed1", "steady/seed2"}
    assert record["candidates"]["lucky/seed1"]["sr"] == 1.0  # per run, the lucky seed would have won
    by_run = select_run(20, "snn", frames, {"lucky": {"dt": 0.1}, "steady": {"dt": 0.2}}, 0.95, unit="run")
    assert (by_run["config"], by_run["seed"], by_run["seeds"], by_run["winner"]) == ("lucky", 1, [1, 2], "lucky/seed1")
    assert by_run["unit"] == "run" and by_run["passing"] == ["lucky/seed1", "steady/seed1", "steady/seed2"]
    assert by_run["rule"].startswith("per training run") and by_run["hparams"] == {"dt": 0.1}
    with pytest.raises(ValueError, match="selection unit 'seed' is unknown; choose one of config, run"):
        select_run(20, "snn", frames, {"lucky": {}, "steady": {}}, 0.95, unit="seed")


def test_pooled_path_length_weighs_every_successful_episode():
    frames = {("c", 1): episodes([True] * 4, [10.0] * 4), ("c", 2): episodes([True, False, False, False], [20.0] * 4)}
    pooled = pooled_by_config(frames)["c"]
    assert len(pooled) == 8 and select_from_episodes({"c": pooled}, 0.5)["candidates"]["c"]["pl"] == 12.0


def test_with_one_seed_configs_are_the_runs_and_the_reported_seed_is_the_first_listed():
    frames = {("act-relu", 3): episodes([True] * 4, [20.0] * 4), ("act-tanh", 3): episodes([True] * 4, [18.0] * 4)}
    record = select_run(20, "mlp", frames, {"act-relu": {}, "act-tanh": {}}, 0.95)
    assert record["configs"] == {cid.split("/")[0]: summary for cid, summary in record["candidates"].items()}
    assert record["winner"] == "act-tanh/seed3" and record["seeds"] == [3]
    reordered = {("c", 5): episodes([True], [9.0]), ("c", 2): episodes([True], [9.0])}
    assert select_run(20, "qtable", reordered, {"c": {}}, 0.95)["seed"] == 5


def test_no_candidate_is_an_error():
    with pytest.raises(ValueError, match="at least one candidate"):
        select_candidate({}, 0.95)


candidate = st.builds(
    summary,
    sr=st.sampled_from([0.0, 0.5, 0.9, 0.95, 1.0]),
    pl=st.one_of(st.just(math.nan), st.floats(10, 40)),
    spl=st.floats(0, 1),
)


@settings(max_examples=200, deadline=None)
@given(st.dictionaries(st.text("abc", min_size=1, max_size=3), candidate, min_size=1, max_size=6))
def test_the_rule_holds_for_any_candidates(summaries):
    record = select_candidate(summaries, 0.95)
    winner = summaries[record["winner"]]
    passing = [s for s in summaries.values() if s["sr"] >= 0.95]
    pl = lambda s: math.inf if math.isnan(s["pl"]) else s["pl"]  # noqa: E731
    if passing:
        assert winner["sr"] >= 0.95 and pl(winner) == min(pl(s) for s in passing)
    else:
        assert winner["sr"] == max(s["sr"] for s in summaries.values())
    reordered = dict(reversed(list(summaries.items())))
    assert select_candidate(reordered, 0.95)["winner"] == record["winner"]


@settings(max_examples=200, deadline=None)
@given(st.dictionaries(st.text("abc", min_size=1, max_size=3), candidate, min_size=1, max_size=6))
def test_the_rank_starts_with_the_winner_and_each_candidate_beats_the_next(summaries):
    order = rank(summaries, 0.95)
    assert sorted(order) == sorted(summaries) and order[0] == select_candidate(summaries, 0.95)["winner"]
    for better, worse in zip(order, order[1:], strict=False):
        rest = {better: summaries[better], worse: summaries[worse]}
        assert select_candidate(rest, 0.95)["winner"] == better  # the rule between any two neighbours


def test_the_ranking_lists_every_config_in_the_rules_order_with_the_papers_choice_marked():
    frames = {
        ("f", 1): episodes([True] * 19 + [False], [15.0] * 20),  # SR 0.95, PL 15
        ("g", 1): episodes([True] * 20, [18.0] * 20),  # SR 1.0, PL 18
        ("h", 1): episodes([True] * 10 + [False] * 10, [12.0] * 20),  # SR 0.5: last despite its short paths
    }
    hparams = {"f": {"num_steps": 5, "dt": 0.1}, "g": {"num_steps": 10, "dt": 0.2}, "h": {"num_steps": 5, "dt": 0.2}}
    table = ranking(select_run(20, "snn", frames, hparams, 0.95), hparams, paper_choice="g")
    assert list(table["config"]) == ["f", "g", "h"] and list(table["rank"]) == [1, 2, 3]
    assert list(table["passed"]) == [True, True, False] and list(table["selected"]) == [True, False, False]
    assert list(table["paper_choice"]) == [False, True, False] and set(table["n_candidates"]) == {3}
    assert list(table["num_steps"]) == [5, 10, 5] and list(table["sr"]) == [0.95, 1.0, 0.5]
    assert (table["env"] == 20).all() and (table["agent"] == "snn").all() and table["pl"].iloc[2] == 12.0
    assert not ranking(select_run(20, "snn", frames, hparams, 0.95), hparams)["paper_choice"].any()
    single = ranking(select_run(20, "qtable", {("tabular", 1): frames[("g", 1)]}, {"tabular": {}}, 0.95), {})
    (outcome,) = search_outcomes(pd.concat([table, single]))  # one candidate is no search
    assert (outcome["env"], outcome["agent"], outcome["configs"], outcome["passed"]) == (20, "snn", 3, 2)
    assert outcome["selected"]["config"] == "f" and outcome["paper"]["config"] == "g" and outcome["paper"]["rank"] == 2
    assert search_outcomes(ranking(select_run(20, "snn", frames, hparams, 0.95), hparams))[0]["paper"] is None


def test_the_effects_average_each_hyperparameters_values_over_the_configs_that_have_them():
    frames = {
        ("f", 1): episodes([True] * 19 + [False], [15.0] * 20),  # SR 0.95
        ("g", 1): episodes([True] * 20, [18.0] * 20),  # SR 1.0
        ("h", 1): episodes([True] * 10 + [False] * 10, [12.0] * 20),  # SR 0.5
    }
    hparams = {"f": {"num_steps": 5, "dt": 0.1, "tau": 2}, "g": {"num_steps": 10, "dt": 0.2, "tau": 2},
               "h": {"num_steps": 5, "dt": 0.2, "tau": 2}}  # fmt: skip
    table = ranking(select_run(20, "snn", frames, hparams, 0.95), hparams)
    assert [c for c in table.columns if c not in RANKING_COLUMNS] == ["num_steps", "dt", "tau"]
    single = ranking(select_run(20, "qtable", {("tabular", 1): frames[("g", 1)]}, {"tabular": {}}, 0.95), {})
    effects = hyperparameter_effects(pd.concat([table, single]))
    # num_steps: 5 → f, h (SR 0.725), 10 → g (1.0), spread 0.275; dt: 0.1 → f (0.95), 0.2 → g, h (0.75), 0.2
    assert list(effects["hyperparameter"]) == ["num_steps", "num_steps", "dt", "dt"]  # tau never varies
    assert list(effects["value"]) == [5, 10, 0.1, 0.2] and list(effects["configs"]) == [2, 1, 1, 2]
    assert list(effects["sr"]) == pytest.approx([0.725, 1.0, 0.95, 0.75])
    assert list(effects["passed"]) == [1, 1, 1, 1] and list(effects["best_rank"]) == [1, 2, 1, 2]
    assert list(effects["spread"]) == pytest.approx([0.275, 0.275, 0.2, 0.2])
    assert (effects["env"] == 20).all() and (effects["agent"] == "snn").all()
    assert hyperparameter_effects(single).empty and "spread" in hyperparameter_effects(single).columns
    rates = table.assign(f_max=[100.0, 20.0, 200.0])  # f_max·dt: 10, 4, 40
    effects = hyperparameter_effects(rates)
    assert list(effects.loc[effects["hyperparameter"] == RATE, "value"]) == pytest.approx([4.0, 10.0, 40.0])


def test_winner_file_picks_the_reported_run_or_the_winning_config_of_another_seed():
    runs = [["act-relu", 1], ["act-tanh", 1], ["act-relu", 2], ["act-tanh", 2]]
    files = ["relu1.pt", "tanh1.pt", "relu2.pt", "tanh2.pt"]
    selection = {"winner": "act-tanh/seed1", "config": "act-tanh"}
    assert winner_file(selection, runs, files) == "tanh1.pt"
    assert winner_file(selection, runs, files, seed=2) == "tanh2.pt"
    with pytest.raises(ArtefactError, match="act-tanh/seed3 is not among the candidates"):
        winner_file(selection, runs, files, seed=3)
    with pytest.raises(ValueError):
        winner_file(selection, runs, files[:3])
