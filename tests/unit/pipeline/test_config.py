"""The pipeline configs: the three shipped files, config ids, grid expansion and every rejection."""

from __future__ import annotations

import copy
import shutil
import subprocess
import sys
from dataclasses import fields
from pathlib import Path

import pytest
import yaml

from qspirl.env.grid import EnvConfig
from qspirl.errors import ConfigError
from qspirl.pipeline.config import (
    WORKFLOW_TRAIN_KEYS,
    candidates,
    config_id,
    env_config_of,
    expand_entry,
    merge_configs,
    runs,
    search_space,
    seed_list,
    train_config_of,
)
from qspirl.pipeline.validation import apply_schema, load_config, validate_config
from qspirl.training.config import TrainConfig

ROOT = Path(__file__).resolve().parents[3]
CONFIG = ROOT / "config"
SCHEMA = CONFIG / "schema" / "config.schema.yaml"
PAPER_SPIKING = {  # paper Table hyperparams: (env, agent) -> f_max, T, dt, tau_mem, tau_syn
    (20, "snn"): "fmax100-T10-dt0.2-tm0.02-ts0.01",
    (30, "snn"): "fmax100-T5-dt0.05-tm0.01-ts0.005",
    (40, "snn"): "fmax100-T20-dt0.2-tm0.04-ts0.02",
    (20, "qsnn"): "fmax100-T10-dt0.1-tm0.04-ts0.01",
    (30, "qsnn"): "fmax100-T20-dt0.05-tm0.02-ts0.005",
    (40, "qsnn"): "fmax200-T5-dt0.01-tm0.01-ts0.005",
}


@pytest.fixture(scope="module")
def default() -> dict:
    return load_config(CONFIG / "config.yaml")


def broken(config: dict, **changes) -> dict:
    """A deep copy of ``config`` with dotted keys set, e.g. broken(c, **{"train.episodes": -1})."""
    result = copy.deepcopy(config)
    for dotted, value in changes.items():
        *parents, last = dotted.split(".")
        node = result
        for key in parents:
            node = node[key]
        node[last] = value
    return result


# ----------------------------------------------------------------------------------------------
# The shipped configs
# ----------------------------------------------------------------------------------------------


def test_default_config_is_the_paper_experiment(default):
    assert default["envs"] == [20, 30, 40]
    assert default["agents"] == ["qtable", "mlp", "snn", "qmlp", "qsnn"]
    assert train_config_of(default).episodes == 800
    assert seed_list(default, "validation") == list(range(1000, 1100))
    assert seed_list(default, "test") == list(range(2000, 2100))
    assert default["selection"]["threshold"] == 0.95
    assert default["hardware"] == {
        "env": 20,
        "agent": "qsnn",
        "backend": "fake_fez",
        "shots": 1024,
        "seed": 2000,
        "max_steps": None,
    }
    for env in (20, 30, 40):
        assert list(candidates(default, env, "qtable")) == ["tabular"]
        assert list(candidates(default, env, "mlp")) == ["act-relu"]
        assert list(candidates(default, env, "qmlp")) == ["act-relu"]
    for (env, agent), cid in PAPER_SPIKING.items():
        assert list(candidates(default, env, agent)) == [cid]
    assert default["seeds"]["train"] == [1, 2, 3, 4, 5]
    assert len(runs(default)) == 15 * 5


def test_search_config_is_the_full_grid():
    search = load_config(CONFIG / "search.yaml")
    assert len(runs(search)) == 3 * (540 + 540 + 3 + 3 + 1) == 3261
    for env in (20, 30, 40):
        assert len(candidates(search, env, "snn")) == len(candidates(search, env, "qsnn")) == 540
        assert list(candidates(search, env, "mlp")) == ["act-relu", "act-sigmoid", "act-tanh"]
    assert search_space(search, ["snn", "qsnn"]) == {
        "f_max": [20, 100, 200],
        "num_steps": [5, 10, 15, 20, 30],
        "dt": [0.01, 0.05, 0.1, 0.2],
        "tau_mem": [0.01, 0.02, 0.04],
        "tau_syn": [0.005, 0.01, 0.02],
    }
    assert search_space(search, ["mlp", "qmlp"]) == {"activation": ["relu", "tanh", "sigmoid"]}


def test_smoke_config_is_small_but_complete():
    smoke = load_config(CONFIG / "smoke.yaml")
    assert smoke["envs"] == [20] and sorted(smoke["agents"]) == sorted(["qtable", "mlp", "snn", "qmlp", "qsnn"])
    assert list(candidates(smoke, 20, "mlp")) == ["act-relu", "act-tanh"]
    assert len(candidates(smoke, 20, "snn")) == 3  # one a twin of another (train.twins)
    train = train_config_of(smoke)
    assert train.episodes <= 10 and train.learning_starts < 100
    assert len(seed_list(smoke, "validation")) == len(seed_list(smoke, "test")) == 5
    assert smoke["hardware"]["backend"] == "fake_fez" and smoke["hardware"]["max_steps"] >= 1


def test_seeds_run_overlay_changes_only_the_selection_unit():
    pooled = load_config(CONFIG / "config.yaml")
    by_run = load_config(CONFIG / "config.yaml", CONFIG / "seeds_run.yaml")
    assert (pooled["selection"]["unit"], by_run["selection"]["unit"]) == ("config", "run")
    assert by_run["selection"]["threshold"] == pooled["selection"]["threshold"]
    assert runs(by_run) == runs(pooled)
    assert {k: v for k, v in by_run.items() if k != "selection"} == {
        k: v for k, v in pooled.items() if k != "selection"
    }


@pytest.mark.parametrize("name", ["search.yaml", "smoke.yaml"])
def test_overlay_on_the_default_equals_the_file_alone(name):
    """Snakemake merges --configfile over config/config.yaml; each shipped file sets every key itself."""
    base = yaml.safe_load((CONFIG / "config.yaml").read_text())
    overlay = yaml.safe_load((CONFIG / name).read_text())
    assert merge_configs(base, overlay) == overlay


def test_schema_names_the_library_fields():
    """The schema's allowed train, env and hardware keys are exactly the library's dataclass fields."""
    schema = yaml.safe_load(SCHEMA.read_text())
    train_keys = schema["properties"]["train"]["propertyNames"]["enum"]
    env_keys = schema["$defs"]["env_overrides"]["propertyNames"]["enum"]
    assert sorted(train_keys) == sorted([*WORKFLOW_TRAIN_KEYS, *(f.name for f in fields(TrainConfig))])
    assert sorted(env_keys) == sorted(f.name for f in fields(EnvConfig) if f.name != "size")
    from qspirl.hardware.config import HardwareConfig
    from qspirl.pipeline.plan import HARDWARE_RUN_KEYS

    hardware_keys = schema["properties"]["hardware"]["propertyNames"]["enum"]
    assert sorted(hardware_keys) == sorted([*HARDWARE_RUN_KEYS, *(f.name for f in fields(HardwareConfig))])


def test_schema_enums_are_the_library_choices():
    """Each enum the schema checks is the tuple the library acts on, and every key has its own entry
    (so config/README.md describes it): the schema and the library cannot drift apart."""
    from qspirl.agents.exploration import TAU_SCHEDULES
    from qspirl.agents.hparams import PARAMS
    from qspirl.constants import AGENTS
    from qspirl.env import grid as env
    from qspirl.env.layout import LAYOUTS
    from qspirl.evaluation import selection as select
    from qspirl.hardware.config import CHANNELS
    from qspirl.pipeline import variants as ablation
    from qspirl.pipeline.plan import HARDWARE_AGENTS
    from qspirl.report import latex_document as document
    from qspirl.training.config import DEVICES, EPISODE_SEEDS, SPIKE_REPLAYS

    schema = yaml.safe_load(SCHEMA.read_text())
    defs, props = schema["$defs"], schema["properties"]
    env_props, train_props = defs["env_overrides"]["properties"], props["train"]["properties"]
    assert tuple(defs["agent"]["enum"]) == AGENTS
    assert tuple(env_props["layout"]["enum"]) == LAYOUTS
    assert tuple(env_props["obstacle_distance"]["enum"]) == env.OBSTACLE_DISTANCES
    for key, choices in (("tau_schedule", TAU_SCHEDULES), ("episode_seeds", EPISODE_SEEDS),
                         ("spike_replay", SPIKE_REPLAYS), ("device", DEVICES)):  # fmt: skip
        assert tuple(train_props[key]["enum"]) == choices
    assert tuple(props["selection"]["properties"]["unit"]["enum"]) == select.UNITS
    assert tuple(props["selection"]["properties"]["split"]["enum"]) == select.SPLITS
    assert ablation.PROTOCOL_SWITCHES["selection.split"] == select.SPLITS
    assert tuple(props["report"]["properties"]["engine"]["enum"]) == document.ENGINE_CHOICES
    assert tuple(props["hardware"]["properties"]["channel"]["enum"]) == CHANNELS
    assert tuple(props["hardware"]["properties"]["agent"]["enum"]) == HARDWARE_AGENTS
    switch = props["ablation"]["properties"]["variants"]["items"]["properties"]["switch"]["pattern"]
    assert switch == "^(" + "|".join(ablation.SECTIONS) + ")[.][a-z_]+$"
    assert set(train_props) == set(props["train"]["propertyNames"]["enum"])
    assert set(env_props) == set(defs["env_overrides"]["propertyNames"]["enum"])
    hyperparameters = {field.name for params in PARAMS.values() for field in fields(params)}
    assert set(defs["candidate"]["properties"]) - {"envs"} == hyperparameters


# ----------------------------------------------------------------------------------------------
# Config ids and grids
# ----------------------------------------------------------------------------------------------


def test_config_ids_are_readable_and_independent_of_key_order():
    spiking = {"f_max": 100, "num_steps": 10, "dt": 0.2, "tau_mem": 0.02, "tau_syn": 0.01}
    assert config_id(spiking) == "fmax100-T10-dt0.2-tm0.02-ts0.01"
    assert config_id(dict(reversed(list(spiking.items())))) == "fmax100-T10-dt0.2-tm0.02-ts0.01"
    assert config_id({"f_max": 100.0, "num_steps": 5, "dt": 0.005, "tau_mem": 0.01, "tau_syn": 0.005}) == (
        "fmax100-T5-dt0.005-tm0.01-ts0.005"
    )
    assert config_id({"activation": "relu"}) == "act-relu"
    assert config_id({"activation": "tanh", "hidden": 40}) == "act-tanh-h40"
    assert config_id({}) == "tabular"


def test_a_list_value_is_a_grid():
    grid = expand_entry({"envs": [20], "activation": ["relu", "tanh"], "hidden": [10, 20, 30]})
    assert len(grid) == 6 and {"activation": "tanh", "hidden": 20} in grid
    assert expand_entry({"activation": "relu"}) == [{"activation": "relu"}]
    assert expand_entry({}) == [{}]


def test_envs_restricts_an_entry(default):
    config = broken(default, **{"candidates.mlp": [{"envs": [20], "activation": "tanh"}, {"activation": "relu"}]})
    assert list(candidates(config, 20, "mlp")) == ["act-relu", "act-tanh"]
    assert list(candidates(config, 30, "mlp")) == ["act-relu"]


def test_env_overrides_apply_per_size(default):
    config = broken(default, **{"env": {"max_steps": 200}, "env_by_size": {30: {"n_static": 4}}})
    assert env_config_of(config, 20) == EnvConfig.for_size(20, max_steps=200)
    assert env_config_of(config, 30) == EnvConfig.for_size(30, max_steps=200, n_static=4)


def test_merge_is_deep_for_mappings_and_replaces_lists():
    base = {"a": {"b": 1, "c": [1, 2]}, "d": 1}
    assert merge_configs(base, {"a": {"c": [3]}}) == {"a": {"b": 1, "c": [3]}, "d": 1}
    assert base == {"a": {"b": 1, "c": [1, 2]}, "d": 1}


# ----------------------------------------------------------------------------------------------
# Rejections: the key named, the fix or the allowed values given
# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"agents": ["qtable", "qsnn"], "candidates": {"qtable": [{}]}}, r"candidates has no entry for agent 'qsnn'"),
        ({"envs": [20, 25]}, r"envs: size 25 .*env_by_size: \{25: \{n_static: N, n_dynamic: M\}\}"),
        ({"env_by_size": {40: {"n_static": 3}}, "envs": [20]}, r"env_by_size.40 names a size that is not in envs"),
        (
            {"seeds.test": {"first": 1050, "count": 100}},
            r"seeds.validation and seeds.test overlap in 50 seed\(s\) \(1050..1099\)",
        ),
        (
            {"seeds.train": [0], "train.episodes": 1500},
            r"seeds.validation and seeds.train run\(s\) \[0\] \(environment seeds 0..1499\) overlap",
        ),
        (
            {"seeds.train": [5, 6], "train.seed_stride": 700, "train.episode_seeds": "per_run"},
            r"seeds.train run\(s\) \[5\] .*3500..4299.* and seeds.train run\(s\) \[6\]",
        ),
        (
            {"ablation.variants": [{"switch": "train.tau_schedule", "value": "per_step"}]},
            r"ablation.variants\[0\]: train.tau_schedule='per_step' cannot be applied \(it is the default already",
        ),
        (
            {"ablation.variants": [{"switch": "hparams.neuron", "value": "exact", "agents": ["qtable"]}]},
            r"ablation.variants\[0\]: .*agent qtable has no hyperparameter 'neuron'",
        ),
        (
            {"ablation.variants": [{"switch": "env.layout", "value": "grid"}]},
            r"ablation.variants\[0\]: env.layout='grid' cannot be applied .*'paper', 'uniform'",
        ),
        (
            {"ablation.variants": [{"switch": "selection.threshold", "value": 0.5}]},
            r"protocol switches are evaluate.mask_invalid, selection.unit, selection.split, qtable.encoding_draws",
        ),
        (
            {"ablation.variants": [{"switch": "qtable.encoding_draws", "value": 0}]},
            r"qtable.encoding_draws=0 cannot be applied \(the number of encoding draws is a whole number, at least 1\)",
        ),
        (
            {"qtable.encoding_draws": 10},
            r"qtable.encoding_draws is 10, but the hardware run replays one Poisson realisation per state; "
            r"set hardware.backend: none",
        ),
        (
            {"seeds.train": [0], "train.episodes": 1500, "seeds.validation": {"first": 5000, "count": 100}},
            r"seeds.train: training seed 0 uses environment seeds 0..1499, which overlap the reserved seeds 1000..1099",
        ),
        ({"train.warmup": 3}, r"train keys \['warmup'\] are unknown; allowed: \['batch_size', 'bootstrap_on_timeout'"),
        ({"hardware.seed": 1000}, r"hardware.seed=1000 is not a test seed; choose one of 2000..2099"),
        (
            {"candidates.mlp": [{"activation": "gelu"}]},
            r"candidates.mlp\[0\]: .*activation='gelu'.*relu, tanh, sigmoid",
        ),
        ({"candidates.mlp": [{"activation": ["relu", "relu"]}]}, r"candidates.mlp lists config act-relu twice"),
        ({"candidates.snn": [{"envs": [20], "f_max": 100}]}, r"candidates.snn has no candidate for env 30"),
        (
            {"figures.trajectory_agent": "snn", "agents": ["qtable", "qsnn"]},
            r"figures.trajectory_agent='snn' is not a configured agent",
        ),
        ({"hardware.backend": "fake_nowhere"}, r"hardware.backend='fake_nowhere' is not a fake device"),
    ],
)
def test_validate_config_rejects(default, changes, message):
    with pytest.raises(ConfigError, match=message):
        validate_config(broken(default, **changes))


def test_a_size_with_its_obstacle_counts_is_accepted(default):
    config = broken(default, envs=[20, 25], env_by_size={25: {"n_static": 8, "n_dynamic": 2}}, agents=["qtable"])
    config["figures"]["trajectory_agent"] = "qtable"
    validate_config(config)
    assert env_config_of(config, 25).n_static == 8


@pytest.mark.parametrize(
    ("changes", "message"),
    [
        ({"agents": ["qtable", "qsnm"]}, r"config\['agents'\]\[1\]: 'qsnm' is not one of \['qtable', 'mlp'"),
        ({"agents": ["qtable", "qtable"]}, r"config\['agents'\]: \['qtable', 'qtable'\] has non-unique elements"),
        ({"candidates.qsnm": [{}]}, r"config\['candidates'\]: 'qsnm' is not one of \['qtable', 'mlp'"),
        ({"train.episodes": -1}, r"config\['train'\]\['episodes'\]: -1 is less than the minimum of 1"),
        ({"train.learning_starts": -5}, r"config\['train'\]\['learning_starts'\]: -5 is less than the minimum of 0"),
        ({"train.warmup": 3}, r"config\['train'\]: 'warmup' is not one of \['episodes', 'gamma'"),
        (
            {"resources.train.qsnn": {"mem_mb": 1000, "runtime": -1}},
            r"config\['resources'\]\['train'\]\['qsnn'\]\['runtime'\]: -1 is less than the minimum of 1",
        ),
        ({"hardware.shots": 0}, r"config\['hardware'\]\['shots'\]: 0 is less than the minimum of 1"),
        ({"selection.threshold": 1.5}, r"config\['selection'\]\['threshold'\]: 1.5 is greater than the maximum of 1"),
        ({"statistics.n_resamples": 0}, r"config\['statistics'\]\['n_resamples'\]: 0 is less than the minimum of 1"),
        ({"seeds.train": [1, -1]}, r"config\['seeds'\]\['train'\]\[1\]: -1 is less than the minimum of 0"),
        ({"env.size": 30}, r"config\['env'\]: 'size' is not one of \['n_static'"),
        (
            {"candidates.mlp": [{"activation": []}]},
            r"config\['candidates'\]\['mlp'\]\[0\]\['activation'\]: .*should be non-empty",
        ),
        ({"hardware.max_steps": 0}, r"config\['hardware'\]\['max_steps'\]: .*0 is less than the minimum of 1"),
        ({"hardware.agent": "mlp"}, r"config\['hardware'\]\['agent'\]: 'mlp' is not one of \['qsnn'\]"),
        ({"hardware.env": 3}, r"config\['hardware'\]\['env'\]: 3 is less than the minimum of 4"),
        ({"hardware.env": "twenty"}, r"config\['hardware'\]\['env'\]: 'twenty' is not of type 'integer'"),
        (
            {"resources.train.mlp": {"mem_mb": -1, "runtime": 5}},
            r"config\['resources'\]\['train'\]\['mlp'\]\['mem_mb'\]",
        ),
        ({"seeds.validation": {"first": 1000}}, r"config\['seeds'\]\['validation'\]: 'count' is a required property"),
        ({"envs": [20, 3]}, r"config\['envs'\]\[1\]: 3 is less than the minimum of 4"),
        ({"report.engine": "pdflatex"}, r"config\['report'\]\['engine'\]: 'pdflatex' is not one of \['auto'"),
        ({"statistics.seed": -1}, r"config\['statistics'\]\['seed'\]: -1 is less than the minimum of 0"),
        ({"train.bundle": 0}, r"config\['train'\]\['bundle'\]: 0 is not valid under any of the given schemas"),
        ({"train.bundle": {"qsnm": 2}}, r"config\['train'\]\['bundle'\]: .*'qsnm' is not one of"),
        ({"train.device": "gpu"}, r"config\['train'\]\['device'\]: 'gpu' is not one of \['cpu', 'cuda', 'auto'\]"),
    ],
)
def test_schema_rejects(default, changes, message):
    with pytest.raises(ConfigError, match=message):
        apply_schema(broken(default, **changes), SCHEMA)


def test_the_bundle_size_is_no_part_of_a_runs_train_config(default):
    """``train.bundle`` sets how many runs a job trains, not what a run is: its train config is the same."""
    for bundle in (1, 4, {"qsnn": 2}):
        config = broken(default, **{"train.bundle": bundle})
        apply_schema(config, SCHEMA)
        assert train_config_of(config) == train_config_of(default)


def test_an_unknown_device_names_the_choices():
    with pytest.raises(ConfigError, match=r"train.device='gpu' is unknown; choose one of cpu, cuda, auto"):
        train_config_of({"train": {"device": "gpu"}})


def test_load_config_always_checks_the_schema(tmp_path):
    """A config outside config/ is checked against the source tree's schema; a missing schema is refused."""
    broken_train = yaml.safe_load((CONFIG / "config.yaml").read_text())
    broken_train["train"]["episodes"] = 0
    (tmp_path / "mine.yaml").write_text(yaml.safe_dump(broken_train))
    with pytest.raises(ConfigError, match=r"config\['train'\]\['episodes'\]: 0 is less than the minimum of 1"):
        load_config(tmp_path / "mine.yaml")
    with pytest.raises(ConfigError, match=r"no config schema at .*missing.yaml; pass load_config\(\.\.\., schema="):
        load_config(CONFIG / "config.yaml", schema=tmp_path / "missing.yaml")


def test_schema_fills_defaults():
    config = yaml.safe_load((CONFIG / "config.yaml").read_text())
    for section in ("selection", "evaluate", "qtable", "figures", "env", "env_by_size", "statistics", "report",
                    "ablation"):  # fmt: skip
        del config[section]
    del config["hardware"]["shots"]
    apply_schema(config, SCHEMA)
    assert config["evaluate"] == {"mask_invalid": False} and config["ablation"] == {"variants": []}
    assert config["qtable"] == {"encoding_seed": 0, "encoding_draws": 1}
    assert config["selection"] == {"threshold": 0.95, "unit": "config", "split": "validation"}
    assert config["statistics"] == {"n_resamples": 10000, "seed": 0} and config["report"] == {"engine": "auto"}
    assert config["figures"] == {"trajectory_agent": "qsnn", "rolling_window": 50}
    assert config["hardware"]["shots"] == 1024 and config["env"] == {}
    validate_config(config)


# ----------------------------------------------------------------------------------------------
# Rejected before any job runs, by the Snakefile
# ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("overlay", "message"),
    [
        ({"agents": ["qtable", "qsnm"]}, "'qsnm' is not one of ['qtable', 'mlp', 'snn', 'qmlp', 'qsnn']"),
        ({"seeds": {"test": {"first": 1050, "count": 100}}}, "seeds.validation and seeds.test overlap"),
    ],
)
def test_snakemake_refuses_a_broken_config(tmp_path, overlay, message):
    for name in ("Snakefile", "workflow", "config", "profiles"):
        source = ROOT / name
        (shutil.copytree if source.is_dir() else shutil.copy)(source, tmp_path / name)
    (tmp_path / "broken.yaml").write_text(yaml.safe_dump(overlay))
    result = subprocess.run(
        [sys.executable, "-m", "snakemake", "-n", "--configfile", "broken.yaml"],
        cwd=tmp_path, capture_output=True, text=True, timeout=120,
    )  # fmt: skip
    assert result.returncode != 0
    assert message in result.stdout + result.stderr
    assert not (tmp_path / "results").exists()


def test_an_overlay_given_alone_is_refused_with_the_order_that_works(tmp_path):
    overlay = tmp_path / "mine.yaml"
    overlay.write_text("train:\n  episodes: 400\n")
    with pytest.raises(ConfigError, match="required property; an overlay alone is not a config: list config/config"):
        load_config(overlay, schema=CONFIG / "schema" / "config.schema.yaml")
    assert load_config(CONFIG / "config.yaml", overlay)["train"]["episodes"] == 400


def test_the_overlay_example_of_the_config_reference_loads_as_it_says(tmp_path):
    page = (CONFIG / "README.md").read_text()
    example = page.split("## Overlays", 1)[1].split("```yaml\n", 1)[1].split("```", 1)[0]
    overlay = tmp_path / "mine.yaml"
    overlay.write_text(example)
    config = load_config(CONFIG / "config.yaml", overlay)
    assert config["train"]["episodes"] == 400
    assert list(candidates(config, 20, "mlp")) == ["act-tanh"]
    assert list(candidates(config, 20, "qmlp")) == ["act-relu"]  # the rest stays the default's


@pytest.mark.parametrize(
    ("change", "first"),
    [
        ({"train": {"episodes": "7"}}, "config['train']['episodes']: '7' is not of type 'integer'; a nested value "
         "given with snakemake --config arrives as a string: put it in an overlay file"),
        ({"train": "{episodes: 7}"}, "config['train']: '{episodes: 7}' is not of type 'object'; a nested value"),
        ({"train": {"episodes": 0}}, "config['train']['episodes']: 0 is less than the minimum of 1"),
    ],
)  # fmt: skip
def test_a_schema_error_names_its_key_first_and_says_when_a_string_came_from_the_command_line(change, first):
    config = merge_configs(yaml.safe_load((CONFIG / "config.yaml").read_text()), change)
    with pytest.raises(ConfigError) as refused:
        apply_schema(config, SCHEMA)
    assert str(refused.value).startswith(first) and "\n" not in str(refused.value)
    assert ("overlay file" in str(refused.value)) == ("nested" in first)


def test_a_yaml_syntax_error_names_the_file_line_and_column(tmp_path):
    broken = tmp_path / "broken.yaml"
    broken.write_text("train:\n  episodes: 3\n  seeds: [1, 2\n")
    with pytest.raises(ConfigError, match=rf"^{broken}:4:1: not valid YAML: expected ',' or ']'"):
        load_config(CONFIG / "config.yaml", broken)
