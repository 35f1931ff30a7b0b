"""What the workflow builds for a config (qspirl.pipeline.plan), against the shipped configs and small overlays."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from qspirl.errors import ConfigError
from qspirl.hardware.config import HardwareConfig
from qspirl.pipeline.plan import (
    DEFAULT_BUNDLE,
    DEFAULT_STEP_COST_MS,
    RESUME_PRIORITY,
    Plan,
    bundle_budget,
    bundle_sizes,
    family_agents,
    family_search_space,
    hardware_settings,
    owns_table,
    train_cost,
    train_priority,
    variant_draws,
)
from qspirl.pipeline.validation import load_config
from qspirl.pipeline.variants import BASELINE

CONFIG = Path(__file__).resolve().parents[3] / "config"
AGENTS = ["qtable", "mlp", "snn", "qmlp", "qsnn"]


def plan_of(*names: str, tmp_path: Path | None = None, overlay: dict | None = None) -> Plan:
    """The plan of config/config.yaml with the named shipped files and an ``overlay`` on top."""
    paths = [CONFIG / "config.yaml", *(CONFIG / name for name in names)]
    if overlay is not None:
        assert tmp_path is not None
        paths.append(tmp_path / "overlay.yaml")
        paths[-1].write_text(yaml.safe_dump(overlay))
    return Plan.of(load_config(*paths))


@pytest.fixture(scope="module")
def default() -> Plan:
    return plan_of()


@pytest.fixture(scope="module")
def smoke() -> Plan:
    return plan_of("smoke.yaml")


def test_the_default_plan_is_the_papers_experiment(default):
    assert (default.envs, default.agents, default.train_seeds) == ([20, 30, 40], AGENTS, [1, 2, 3, 4, 5])
    assert default.reported_seed == 1
    assert default.validation_seeds == list(range(1000, 1100)) and default.test_seeds == list(range(2000, 2100))
    assert default.runs_of(20, "qsnn") == [("fmax100-T10-dt0.1-tm0.04-ts0.01", seed) for seed in range(1, 6)]
    assert default.runs_of("30", "qtable", seed="2") == [("tabular", 2)]
    assert default.runs_of(30, "qtable", seed=6) == []
    assert sum(len(default.runs_of(env, agent)) for env, agent in default.pairs()) == 15 * 5
    assert len(default.seed_keys()) == 15 * 5
    assert default.variants == {} and not default.ledger and default.seed_study
    assert (default.hardware_env, default.hardware_agent, default.backend) == (20, "qsnn", "fake_fez")
    assert default.hardware_configured and default.noisy_eval and not default.hardware_skipped_with_warning
    # Five training seeds, no variants: the seed study, no ledger; fake_fez is local, so the noisy evaluation runs.
    assert default.report_sections() == ["hyperparams", "seeds", "hardware", "circuit", "noisy"]


def test_candidates_are_key_sorted_and_a_config_id_not_configured_is_refused(smoke):
    hparams = smoke.hparams_of("20", "mlp", "act-tanh")
    assert list(hparams) == sorted(hparams) and hparams["activation"] == "tanh"
    with pytest.raises(
        ValueError, match=r"config 'act-gelu' is not a candidate of mlp at env 20; configured: act-relu, act-tanh"
    ):
        smoke.hparams_of(20, "mlp", "act-gelu")
    with pytest.raises(ValueError, match="configured: none"):
        smoke.hparams_of(30, "mlp", "act-relu")


def test_the_smoke_plan_runs_two_candidates_of_mlp_and_snn_and_every_ledger_variant_once(smoke):
    assert (smoke.envs, smoke.agents, smoke.train_seeds) == ([20], AGENTS, [1])
    assert smoke.runs_of(20, "mlp") == [("act-relu", 1), ("act-tanh", 1)]
    assert [cid for cid, _ in smoke.runs_of(20, "snn")] == [
        "fmax100-T10-dt0.2-tm0.02-ts0.01",
        "fmax100-T5-dt0.2-tm0.02-ts0.01",
        "fmax200-T5-dt0.1-tm0.02-ts0.01",
    ]
    assert smoke.twins_of(20, "snn") == {("fmax200-T5-dt0.1-tm0.02-ts0.01", 1): ("fmax100-T5-dt0.2-tm0.02-ts0.01", 1)}
    assert smoke.pairs() == [[20, agent] for agent in AGENTS]
    assert smoke.pairs(["qsnn", "snn"]) == [[20, "snn"], [20, "qsnn"]]  # the configured order
    assert smoke.seed_keys() == [[20, agent, 1] for agent in AGENTS]
    keys = smoke.ledger_keys()
    assert keys["validation"] == [[20, agent, 1] for agent in AGENTS]
    tested = [name for name, variant in smoke.variants.items() if variant.tested]
    assert len(tested) == 14  # the protocol variants reuse the default runs' episodes
    assert [key for key in keys["test"] if key[0] == BASELINE] == [[BASELINE, 20, agent, 1] for agent in AGENTS]
    assert sorted(key[0] for key in keys["test"] if key[0] != BASELINE) == sorted(tested)
    assert ["env.layout-uniform", 20, "qtable", 1] in keys["test"]
    assert smoke.report_sections() == ["hyperparams", "search", "hardware", "circuit", "noisy", "ledger"]


def test_the_quick_ablation_flips_each_switch_on_three_seeds_without_hardware():
    plan = plan_of("ablation_quick.yaml")
    assert (plan.envs, plan.agents, plan.train_seeds) == ([20], ["qtable", "snn"], [1, 2, 3])
    # Per seed: the Q-table's default and 7 variants, the SNN's default and 12 variants.
    assert len(plan.ledger_keys()["test"]) == 3 * (8 + 13)
    assert len(plan.ledger_keys()["validation"]) == 3 * 2
    assert plan.backend == "none" and not plan.hardware_built and not plan.hardware_skipped_with_warning
    assert plan.report_sections() == ["hyperparams", "seeds", "ledger"]


def test_the_draws_ledger_converts_the_default_runs_at_30_and_40_again_and_trains_nothing_new(default):
    plan = plan_of("ablation_draws.yaml")
    assert (plan.envs, plan.agents, plan.train_seeds) == ([30, 40], ["snn", "qsnn"], [1, 2, 3, 4, 5])
    assert list(plan.variants) == ["qtable.encoding_draws-10"]
    assert len(plan.ledger_keys()["test"]) == 2 * 2 * 5 * 2  # env × agent × seed × (default, 10 draws)
    assert all(bundle in default.bundles() for bundle in plan.bundles())  # the default pipeline's bundles


def test_one_training_seed_has_no_seed_study(tmp_path):
    plan = plan_of(tmp_path=tmp_path, overlay={"seeds": {"train": [1]}})
    assert plan.train_seeds == [1] and plan.reported_seed == 1 and not plan.seed_study
    assert plan.report_sections() == ["hyperparams", "hardware", "circuit", "noisy"]


def test_single_runs_competing_have_no_reported_seed_before_selection():
    assert plan_of("seeds_run.yaml").reported_seed is None


@pytest.mark.parametrize(
    ("hardware", "sections", "noisy"),
    [
        ({"backend": "none"}, ["hyperparams"], False),
        ({"backend": "aer"}, ["hyperparams", "hardware", "circuit", "noisy"], True),
        ({"backend": "ibm_fez"}, ["hyperparams", "hardware", "circuit"], False),  # null: off on an IBM device
        ({"backend": "ibm_fez", "noisy_eval": True}, ["hyperparams", "hardware", "circuit", "noisy"], True),
        ({"backend": "aer", "noisy_eval": False}, ["hyperparams", "hardware", "circuit"], False),
    ],
)
def test_the_backend_decides_the_hardware_sections(tmp_path, hardware, sections, noisy):
    plan = plan_of(tmp_path=tmp_path, overlay={"hardware": hardware})
    assert plan.report_sections() == [sections[0], "seeds", *sections[1:]]
    assert plan.noisy_eval_built == noisy


def test_the_hardware_run_is_the_configured_env_and_agent(tmp_path):
    at_30 = plan_of(tmp_path=tmp_path, overlay={"envs": [30], "hardware": {"env": 30}})
    assert (at_30.hardware_env, at_30.hardware_configured, at_30.hardware_built) == (30, True, True)
    untrained = plan_of(tmp_path=tmp_path, overlay={"envs": [30]})
    assert not untrained.hardware_configured and untrained.hardware_skipped_with_warning
    assert untrained.report_sections() == ["hyperparams", "seeds"] and not untrained.noisy_eval
    no_qsnn = plan_of(tmp_path=tmp_path, overlay={"agents": ["qtable"], "figures": {"trajectory_agent": "qtable"}})
    assert not no_qsnn.hardware_configured and no_qsnn.hardware_skipped_with_warning
    assert no_qsnn.report_sections() == ["seeds"]  # the Q-table is in no hyperparameter family
    skipped = plan_of(tmp_path=tmp_path, overlay={"envs": [30], "hardware": {"backend": "none"}})
    assert not skipped.hardware_skipped_with_warning  # backend none skips without a warning


def test_a_hardware_jobs_section_leaves_out_which_run_plays():
    """hardware.env and hardware.agent pick the run (the rules' inputs); the job's section is what
    HardwareConfig takes, the same as without them, so setting them reruns no hardware job."""
    hardware = {"env": 30, "agent": "qsnn", "backend": "fake_fez", "shots": 128, "seed": 2000}
    settings = hardware_settings(hardware, "aer")
    assert settings == {"backend": "aer", "seed": 2000, "shots": 128}
    assert HardwareConfig.from_dict(settings).shots == 128
    with pytest.raises(ConfigError, match="fake_nowhere"):
        hardware_settings(hardware, "fake_nowhere")


def test_the_hyperparameter_table_reports_the_network_families():
    assert sorted(family_agents()) == ["mlp", "qmlp", "qsnn", "snn"]
    config = load_config(CONFIG / "config.yaml", CONFIG / "smoke.yaml")
    space = family_search_space(config)
    assert space["MLP"]["activation"] == ["relu", "tanh"]  # the smoke MLP's two candidates, QMLP's relu


def test_a_variants_table_and_encoding_draws(smoke):
    variants = smoke.variants
    config = load_config(CONFIG / "config.yaml", CONFIG / "smoke.yaml")
    assert variant_draws(config, variants["qtable.encoding_draws-10"]) == 10
    assert variant_draws(config, variants["env.layout-uniform"]) == config["qtable"]["encoding_draws"] == 1
    assert owns_table(variants["qtable.encoding_draws-10"]) and owns_table(variants["env.layout-uniform"])
    assert not owns_table(variants["evaluate.mask_invalid-true"]) and not owns_table(None)


# ----------------------------------------------------------------------------------------------
# Training bundles
# ----------------------------------------------------------------------------------------------


def test_train_bundle_sizes_default_per_agent_or_one_for_all():
    assert bundle_sizes(None) == DEFAULT_BUNDLE
    assert bundle_sizes(1) == dict.fromkeys(AGENTS, 1)
    assert bundle_sizes({"qsnn": 2}) == {**DEFAULT_BUNDLE, "qsnn": 2}


def test_a_bundle_job_budgets_its_runs_one_after_the_other_and_a_little_memory_per_further_run():
    assert bundle_budget({"mem_mb": 2000, "runtime": 60}, 1) == {"mem_mb": 2000, "runtime": 60}
    assert bundle_budget({"mem_mb": 2000, "runtime": 60}, 4) == {"mem_mb": 2300, "runtime": 240}


def test_a_bundle_costs_its_runs_steps_at_its_agents_cost_per_step():
    # 800 episodes at 40×40 are 32,000 steps a run; the SNN's step at T = 20 0.6 + 0.2·20 = 4.6 ms
    assert train_cost("snn", 40, [{"num_steps": 20}] * 5, 800) == pytest.approx(5 * 32_000 * 4.6e-3)
    assert train_cost("qmlp", 20, [{"activation": "relu"}], 400) == pytest.approx(8_000 * 3.1e-3)
    assert train_cost("new_agent", 20, [{}], 800) == pytest.approx(16_000 * DEFAULT_STEP_COST_MS[0] / 1000)


def test_training_jobs_go_checkpointed_first_then_longest_first():
    cost = {
        (env, agent, steps): train_cost(agent, env, [{"num_steps": steps}] * 5, 800)
        for env, agent, steps in [
            (40, "snn", 20),
            (20, "snn", 10),
            (20, "qsnn", 10),
            (40, "qsnn", 5),
            (20, "qtable", 1),
        ]
    }
    # the 40×40 SNN at T = 20 is dearer than a 20×20 or 40×40 QSNN at T ≤ 10, as make paper measured
    assert cost[(40, "snn", 20)] > cost[(40, "qsnn", 5)] > cost[(20, "qsnn", 10)] > cost[(20, "snn", 10)]
    priorities = {key: train_priority(value, checkpointed=False) for key, value in cost.items()}
    assert sorted(priorities, key=priorities.get)[0] == (20, "qtable", 1)
    assert train_priority(1.0, checkpointed=True) == RESUME_PRIORITY > max(priorities.values())
    assert train_priority(1e12, checkpointed=False) < RESUME_PRIORITY and train_priority(0.0, False) >= 1


def test_bundle_one_is_one_job_per_run(tmp_path):
    plan = plan_of("smoke.yaml", tmp_path=tmp_path, overlay={"train": {"bundle": 1}})
    bundles = plan.bundles()
    runs = [(env, agent, *run) for env, agent in plan.pairs() for run in plan.runs_of(env, agent)
            if run not in plan.twins_of(env, agent)]  # fmt: skip
    assert [(b.env, b.agent, *b.members[0]) for b in bundles] == runs
    assert all(len(b.members) == 1 for b in bundles)
    assert [b.name for b in bundles][:3] == ["20_qtable_000", "20_mlp_000", "20_mlp_001"]


def test_bundles_group_compatible_runs_and_cut_them_at_the_agents_size(smoke, tmp_path):
    """The smoke SNN candidates differ in num_steps (a shape), so they train apart; the MLP's in the
    activation only, so they share a bundle."""
    assert [(b.name, b.members) for b in smoke.bundles_of(20, "mlp")] == [
        ("20_mlp_000", (("act-relu", 1), ("act-tanh", 1)))
    ]
    assert [len(b.members) for b in smoke.bundles_of(20, "snn")] == [1, 1]
    plan = plan_of("search.yaml", tmp_path=tmp_path, overlay={"train": {"bundle": {"snn": 5}}})
    for env, agent in plan.pairs():
        bundles, twins = plan.bundles_of(env, agent), plan.twins_of(env, agent)
        trained = sorted(run for b in bundles for run in b.members)
        assert trained == sorted(run for run in plan.runs_of(env, agent) if run not in twins)
        assert set(twins.values()) <= set(trained)
        assert all(1 <= len(b.members) <= plan.bundle_sizes[agent] for b in bundles)
        assert [b.index for b in bundles] == list(range(len(bundles)))
        # The paper's grid: 12 (f_max, Δt) pairs, 8 products, of which 20 and 40 saturate the encoder.
        assert len(twins) == (225 if agent in ("snn", "qsnn") else 0)
    assert len({b.name for b in plan.bundles()}) == len(plan.bundles())


def test_twins_copy_the_first_run_of_their_f_max_dt_product_unless_told_to_train(tmp_path):
    grid = {"candidates": {"snn": [{"f_max": [20, 100], "dt": [0.01, 0.05], "num_steps": 5}]},
            "seeds": {"train": [1, 2]}, "envs": [20]}  # fmt: skip
    plan = plan_of(tmp_path=tmp_path, overlay=grid)
    twin, source = "fmax20-T5-dt0.05", "fmax100-T5-dt0.01"  # 20 · 0.05 = 100 · 0.01; 0.2 and 5 are alone
    assert set(plan.candidates[(20, "snn")]) == {twin, source, "fmax20-T5-dt0.01", "fmax100-T5-dt0.05"}
    assert plan.twins_of(20, "snn") == {(twin, 1): (source, 1), (twin, 2): (source, 2)}
    trained = [run for bundle in plan.bundles_of(20, "snn") for run in bundle.members]
    assert len(trained) == 6 and (twin, 1) not in trained and (source, 1) in trained
    exact_grid = {**grid, "candidates": {"snn": [{**grid["candidates"]["snn"][0], "neuron": "exact"}]}}
    exact = plan_of(tmp_path=tmp_path, overlay=exact_grid)
    assert exact.twins_of(20, "snn") == {}
    every = plan_of(tmp_path=tmp_path, overlay={**grid, "train": {"twins": "train"}})
    assert every.twins_of(20, "snn") == {} and sum(len(b.members) for b in every.bundles_of(20, "snn")) == 8


def test_a_seed_added_at_the_end_changes_only_the_last_bundle_of_each_group(tmp_path):
    sizes = {"train": {"bundle": {"mlp": 3}}, "candidates": {"mlp": [{"activation": ["relu", "tanh"]}]}}
    before = plan_of(tmp_path=tmp_path, overlay={**sizes, "seeds": {"train": [1, 2, 3]}}).bundles_of(20, "mlp")
    after = plan_of(tmp_path=tmp_path, overlay={**sizes, "seeds": {"train": [1, 2, 3, 4]}}).bundles_of(20, "mlp")
    assert [b.members for b in before] == [(("act-relu", 1), ("act-tanh", 1), ("act-relu", 2)),
                                           (("act-tanh", 2), ("act-relu", 3), ("act-tanh", 3))]  # fmt: skip
    assert after[:2] == before and after[2].members == (("act-relu", 4), ("act-tanh", 4))


def test_a_run_spec_is_the_pipelines_run_directory_and_hyperparameters(smoke):
    spec = smoke.run_spec(20, "mlp", "act-tanh", 1, Path("out"))
    assert spec.out_dir == Path("out/runs/20/mlp/act-tanh/seed1") and spec.seed == 1
    assert spec.hparams == smoke.hparams_of(20, "mlp", "act-tanh") and spec.agent == "mlp"


def test_the_papers_choice_is_the_default_configs_candidate_where_the_run_searches_it(default, smoke, tmp_path):
    paper = yaml.safe_load((CONFIG / "config.yaml").read_text())
    search = plan_of("search.yaml")
    assert search.search and smoke.search and not default.search
    choices = search.paper_choices(paper)
    assert len(choices) == 15 and None not in choices.values()
    assert choices[(20, "snn")] == "fmax100-T10-dt0.2-tm0.02-ts0.01" and choices[(40, "mlp")] == "act-relu"
    assert choices[(20, "snn")] in search.candidates[(20, "snn")] and len(search.candidates[(20, "snn")]) == 540
    assert default.paper_choices(paper) == {key: next(iter(found)) for key, found in default.candidates.items()}
    smoke_choices = smoke.paper_choices(paper)
    assert smoke_choices[(20, "mlp")] == "act-relu" and smoke_choices[(20, "snn")] == choices[(20, "snn")]
    snn20 = plan_of("search.yaml", "search_snn20.yaml")
    assert (snn20.envs, snn20.agents, len(snn20.candidates[(20, "snn")])) == ([20], ["snn"], 540)
    assert snn20.paper_choices(paper) == {(20, "snn"): choices[(20, "snn")]} and not snn20.hardware_built
    snn30 = plan_of("search.yaml", "search_snn30.yaml")
    assert (snn30.envs, snn30.agents, len(snn30.candidates[(30, "snn")]), len(snn30.bundles())) == (
        [30],
        ["snn"],
        540,
        20,
    )
    assert snn30.paper_choices(paper) == {(30, "snn"): choices[(30, "snn")]} and not snn30.hardware_built
    qsnn20 = plan_of("search.yaml", "search_qsnn20.yaml")
    assert (qsnn20.envs, qsnn20.agents, len(qsnn20.candidates[(20, "qsnn")])) == ([20], ["qsnn"], 540)
    assert qsnn20.paper_choices(paper) == {(20, "qsnn"): choices[(20, "qsnn")]} and qsnn20.hardware_built
    dense = plan_of("search.yaml", "search_dense.yaml")
    assert (dense.envs, dense.agents, len(dense.bundles())) == ([20, 30, 40], ["qtable", "mlp", "qmlp"], 9)
    assert dense.paper_choices(paper) == {key: choices[key] for key in dense.candidates} and not dense.hardware_built
    assert sorted(dense.candidates[(40, "qmlp")]) == ["act-relu", "act-sigmoid", "act-tanh"]
    sigmoid = plan_of("sigmoid.yaml")
    assert (sigmoid.agents, sigmoid.train_seeds, len(sigmoid.bundles())) == (["mlp", "qmlp"], [1, 2, 3, 4, 5], 6)
    assert {cfg for found in sigmoid.candidates.values() for cfg in found} == {"act-sigmoid"}
    winners = plan_of("winners20.yaml")
    assert (winners.envs, winners.agents, winners.train_seeds) == ([20], ["snn", "qsnn"], [1, 2, 3, 4, 5])
    assert {key: list(found) for key, found in winners.candidates.items()} == {
        (20, "snn"): ["fmax100-T30-dt0.05-tm0.01-ts0.02"],
        (20, "qsnn"): ["fmax20-T5-dt0.2-tm0.02-ts0.01"],
    }
    assert not set(winners.paper_choices(paper).values()) & set(choices.values()) and not winners.hardware_built
    winners30 = plan_of("winners30.yaml")
    assert (winners30.envs, winners30.agents, winners30.train_seeds) == ([30], ["snn"], [1, 2, 3, 4, 5])
    assert list(winners30.candidates[(30, "snn")]) == ["fmax100-T20-dt0.1-tm0.04-ts0.02"]
    elsewhere = {"envs": [20], "candidates": {"snn": [{"f_max": 100, "num_steps": [5, 20], "dt": 0.2}]}}
    assert plan_of(tmp_path=tmp_path, overlay=elsewhere).paper_choices(paper)[(20, "snn")] is None
