"""The reproduction ledger: variants parsed from the config, and the ledger's numbers by hand."""

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from scipy import stats as scipy_stats

from qspirl.errors import ConfigError
from qspirl.pipeline.config import merge_configs
from qspirl.pipeline.ledger import ledger_latex, ledger_table
from qspirl.pipeline.validation import load_config, validate_config
from qspirl.pipeline.variants import (
    BASELINE,
    Variant,
    default_value,
    parse_variants,
    variant_env,
    variant_hparams,
    variant_train,
)

CONFIG = Path(__file__).resolve().parents[3] / "config"


@pytest.fixture(scope="module")
def ablation_config() -> dict:
    return load_config(CONFIG / "config.yaml", CONFIG / "ablation.yaml")


def episodes(successes: list[bool], spl: float = 1.0, masked: list[bool] | None = None) -> pd.DataFrame:
    """Test episodes of both protocols: each success on an optimal path scaled to SPL ``spl`` (L* = spl·L);
    the masked protocol's successes are ``masked`` (by default the same)."""
    frames = []
    for protocol, runs in (("unmasked", successes), ("masked", successes if masked is None else masked)):
        frames.append(pd.DataFrame({"protocol": protocol, "seed": range(2000, 2000 + len(runs)), "success": runs,
                                    "path_length": [10.0] * len(runs), "shortest_path_length": [10.0 * spl] * len(runs),
                                    "turn_rate": [0.5] * len(runs)}))  # fmt: skip
    return pd.concat(frames, ignore_index=True)


def test_the_shipped_ablation_names_every_switch(ablation_config):
    variants = parse_variants(ablation_config)
    switches = [variant.switch for variant in variants]
    assert switches == ["env.layout", "env.obstacle_distance", "env.goal_step_penalty", "train.episode_seeds",
                        "train.tau_schedule", "train.explore_valid_only", "train.tabular_lr", "train.spike_replay",
                        "hparams.neuron", "hparams.norse_reset", "hparams.init", "hparams.readout",
                        "hparams.scaling_init", "qtable.encoding_draws", "evaluate.mask_invalid", "selection.unit",
                        "selection.split"]  # fmt: skip
    assert sum(len(v.agents) * 3 for v in variants if v.trains) == 90  # retrainings, 3 seeds each
    by_switch = {variant.switch: variant for variant in variants}
    assert default_value(ablation_config, by_switch["hparams.neuron"]) == "norse"
    assert default_value(ablation_config, by_switch["hparams.norse_reset"]) == "graph"
    assert default_value(ablation_config, by_switch["hparams.init"]) == "torch"
    assert default_value(ablation_config, by_switch["hparams.readout"]) == "mean"
    assert default_value(ablation_config, by_switch["hparams.scaling_init"]) == "uniform"
    assert by_switch["hparams.scaling_init"].agents == ("qsnn",)
    assert default_value(ablation_config, by_switch["train.tau_schedule"]) == "per_step"
    assert default_value(ablation_config, by_switch["evaluate.mask_invalid"]) is False
    assert default_value(ablation_config, by_switch["qtable.encoding_draws"]) == 1
    assert default_value(ablation_config, by_switch["selection.split"]) == "validation"
    assert by_switch["train.tabular_lr"].name == "train.tabular_lr-0.1"
    assert by_switch["evaluate.mask_invalid"].name == "evaluate.mask_invalid-true"
    assert by_switch["qtable.encoding_draws"].converts and not by_switch["qtable.encoding_draws"].trains
    assert by_switch["qtable.encoding_draws"].tested and by_switch["qtable.encoding_draws"].agents == ("snn", "qsnn")
    assert not any(by_switch[s].tested for s in ("evaluate.mask_invalid", "selection.unit", "selection.split"))


def test_a_variant_changes_its_switch_and_nothing_else(ablation_config):
    layout = Variant("env.layout", "uniform", ("qtable",))
    default_env = variant_env(ablation_config, 20, Variant("train.tabular_lr", 0.1, ("qtable",)))
    changed = variant_env(ablation_config, 20, layout)
    assert {key for key in changed if changed[key] != default_env[key]} == {"layout"}
    train = variant_train(ablation_config, Variant("train.tau_schedule", "per_episode", ("qtable",)))
    assert train["tau_schedule"] == "per_episode" and train["episodes"] == 800
    neuron = variant_hparams(ablation_config, 20, "qsnn", Variant("hparams.neuron", "exact", ("qsnn",)))
    assert neuron == {"dt": 0.1, "f_max": 100, "neuron": "exact", "num_steps": 10, "tau_mem": 0.04, "tau_syn": 0.01}


def test_a_variant_that_flips_nothing_or_names_no_switch_is_refused(ablation_config):
    for variants, message in (
        ([{"switch": "env.layout", "value": "paper"}], "the default already"),
        ([{"switch": "env.colour", "value": "red"}], "env.colour='red' cannot be applied"),
        ([{"switch": "selection.unit", "value": "run"}] * 2, "repeats the variant selection.unit-run"),
    ):
        with pytest.raises(ConfigError, match=message):
            validate_config(merge_configs(ablation_config, {"ablation": {"variants": variants}}))


def test_a_variant_applies_to_the_configured_agents_only(ablation_config):
    """An overlay that restricts ``agents`` keeps the variants: each on the configured agents it names."""
    config = merge_configs(ablation_config, {"agents": ["qtable"], "figures": {"trajectory_agent": "qtable"}})
    variants = {variant.switch: variant.agents for variant in parse_variants(config)}
    assert variants["env.layout"] == ("qtable",) and "hparams.neuron" not in variants  # SNN and QSNN only


def test_ledger_numbers_by_hand():
    """Three seeds: default SR 1/2, 1, 1/2; the variant 0, 1/2, 1/2 (SPL = SR here: optimal paths)."""
    config = {"envs": [20], "agents": ["qtable"], "selection": {"threshold": 0.95, "unit": "config"},
              "evaluate": {"mask_invalid": False}}  # fmt: skip
    variant = Variant("train.tabular_lr", 0.1, ("qtable",))
    selection = Variant("selection.unit", "run", ("qtable",))
    default = {1: [True, False], 2: [True, True], 3: [False, True]}
    flipped = {1: [False, False], 2: [True, False], 3: [True, False]}
    test = {(BASELINE, 20, "qtable", seed): episodes(runs) for seed, runs in default.items()}
    test |= {(variant.name, 20, "qtable", seed): episodes(runs) for seed, runs in flipped.items()}
    validation = {(20, "qtable", 1): episodes([True] * 4), (20, "qtable", 2): episodes([True, False]),
                  (20, "qtable", 3): episodes([True] * 4, spl=0.5)}  # fmt: skip
    config["ablation"] = {"variants": []}
    table = ledger_table({**config, "train": {"tabular_lr": 0.005}}, [variant, selection], test, validation)
    assert table["switch"].tolist() == ["(default)", "train.tabular_lr", "selection.unit"]
    row = table.iloc[1]
    half = scipy_stats.t.ppf(0.975, 2) * np.std([0.0, 0.5, 0.5], ddof=1) / math.sqrt(3)
    assert row["sr_mean"] == pytest.approx(1 / 3) and row["sr_low"] == pytest.approx(1 / 3 - half)
    deltas = [-0.5, -0.5, 0.0]
    half = scipy_stats.t.ppf(0.975, 2) * np.std(deltas, ddof=1) / math.sqrt(3)
    assert row["delta_sr_mean"] == pytest.approx(-1 / 3) and row["delta_sr_high"] == pytest.approx(-1 / 3 + half)
    assert row["default"] == "0.005" and row["value"] == "0.1" and row["n_seeds"] == 3
    best = table.iloc[2]  # seeds 1 and 3 pass 0.95 on validation; seed 1 has the higher SPL at equal PL
    assert best["sr_mean"] == 0.5 and math.isnan(best["sr_low"])
    assert best["delta_sr_mean"] == pytest.approx(0.5 - 2 / 3)
    assert table.iloc[0]["sr_mean"] == pytest.approx(2 / 3) and math.isnan(table.iloc[0]["delta_sr_mean"])
    latex = ledger_latex(table)
    assert r"train.tabular\_lr = 0.1 & Q-Table (20) & 0.33 [" in latex and latex.count(r"\midrule") == 3


def test_ledger_reads_the_other_protocol_and_selects_on_the_test_seeds_by_hand():
    """Default (unmasked) SR 1/2, 1, 1/2 over seeds 1–3; masked 1, 1, 1. The mask row reads the masked
    episodes of the same runs (Δ 1/2, 0, 1/2); selecting on the test seeds picks seed 2, the only one
    at SR ≥ 0.95 there, and reports its test SR 1 (Δ 1/3 against the mean 2/3): the flattery."""
    config = {"envs": [20], "agents": ["qtable"], "ablation": {"variants": []},
              "selection": {"threshold": 0.95, "unit": "config", "split": "validation"},
              "evaluate": {"mask_invalid": False}}  # fmt: skip
    mask = Variant("evaluate.mask_invalid", True, ("qtable",))
    split = Variant("selection.split", "test", ("qtable",))
    default = {1: [True, False], 2: [True, True], 3: [False, True]}
    test = {(BASELINE, 20, "qtable", seed): episodes(runs, masked=[True, True]) for seed, runs in default.items()}
    validation = {(20, "qtable", seed): episodes([True] * 4) for seed in default}  # all pass: seed 1 wins (id)
    table = ledger_table(config, [mask, split], test, validation)
    assert table["switch"].tolist() == ["(default)", "evaluate.mask_invalid", "selection.split"]
    masked, chosen = table.iloc[1], table.iloc[2]
    assert masked["sr_mean"] == 1.0 and masked["delta_sr_mean"] == pytest.approx(1 / 3)
    assert masked["value"] == "true" and masked["default"] == "false" and masked["n_seeds"] == 3
    assert chosen["sr_mean"] == 1.0 and chosen["n_seeds"] == 1 and math.isnan(chosen["sr_low"])
    assert chosen["delta_sr_mean"] == pytest.approx(1 / 3) and chosen["default"] == "validation"
    headline_masked = ledger_table({**config, "evaluate": {"mask_invalid": True}}, [], test, validation)
    assert headline_masked.iloc[0]["sr_mean"] == 1.0
