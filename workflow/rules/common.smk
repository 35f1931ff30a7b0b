# Values derived once from the validated config, and the input functions every rule file uses.
# The config is expanded here, once: candidates of every env × agent, the environment of every size.

from dataclasses import asdict
from pathlib import Path

from snakemake.logging import logger

from qspirl.config import (
    candidates,
    env_config_of,
    search_space,
    seed_list,
    train_config_of,
)
from qspirl.models import AGENTS
from qspirl.report import FAMILIES
from qspirl.select import run_id

ENVS = [int(size) for size in config["envs"]]
AGENT_NAMES = list(config["agents"])
TRAIN_SEEDS = [int(seed) for seed in config["seeds"]["train"]]
# Hyperparameters are stored key-sorted, so reordering keys in the YAML triggers no rerun.
CANDIDATES = {
    (env, agent): {
        cid: dict(sorted(hparams.items()))
        for cid, hparams in candidates(config, env, agent).items()
    }
    for env in ENVS
    for agent in AGENT_NAMES
}
ENV_CONFIGS = {env: env_config_of(config, env).to_dict() for env in ENVS}
TRAIN_CONFIG = asdict(train_config_of(config))
VALIDATION_SEEDS = seed_list(config, "validation")
TEST_SEEDS = seed_list(config, "test")
RUN = "results/runs/{env}/{agent}/{cfg}/seed{seed}"
HARDWARE_RULES = Path(workflow.basedir) / "workflow" / "rules" / "hardware.smk"

if config["hardware"]["backend"] != "none" and not HARDWARE_RULES.exists():
    logger.warning(
        f"hardware.backend is {config['hardware']['backend']!r} but {HARDWARE_RULES} does not "
        "exist yet; the hardware outputs are skipped"
    )


wildcard_constraints:
    env=r"\d+",
    agent="|".join(AGENTS),
    cfg=r"[A-Za-z0-9.+_-]+",
    seed=r"\d+",


def runs_of(env, agent):
    """(config id, training seed) of every candidate run of an env × agent, in a stable order."""
    return [
        (cid, seed) for cid in CANDIDATES[(int(env), agent)] for seed in TRAIN_SEEDS
    ]


def candidate_files(env, agent, name):
    """File ``name`` of every candidate run of an env × agent, aligned with ``runs_of``."""
    return [
        f"{RUN}/{name}".format(env=env, agent=agent, cfg=cid, seed=seed)
        for cid, seed in runs_of(env, agent)
    ]


def run_files(name):
    """Input function: file ``name`` of every candidate run of the job's env × agent."""
    return lambda wildcards: candidate_files(wildcards.env, wildcards.agent, name)


def candidate_runs(wildcards):
    """Params: [config id, seed] of every candidate run, aligned with ``run_files``."""
    return [[cid, seed] for cid, seed in runs_of(wildcards.env, wildcards.agent)]


def candidate_hparams(wildcards):
    """Params: config id → hyperparameters of the job's env × agent."""
    return CANDIDATES[(int(wildcards.env), wildcards.agent)]


def run_hparams(wildcards):
    """Params: the hyperparameters of the job's config id (a config id not configured is an error)."""
    found = CANDIDATES.get((int(wildcards.env), wildcards.agent), {})
    if wildcards.cfg not in found:
        raise ValueError(
            f"config {wildcards.cfg!r} is not a candidate of {wildcards.agent} at env "
            f"{wildcards.env}; configured: {', '.join(found) or 'none'}"
        )
    return found[wildcards.cfg]


def env_config(wildcards):
    """Params: the resolved environment constants of the job's size."""
    return ENV_CONFIGS[int(wildcards.env)]


def train_budget(key):
    """Resources: ``mem_mb`` or ``runtime`` (minutes) of one training job of the job's agent."""
    return lambda wildcards: config["resources"]["train"][wildcards.agent][key]


def pairs(agents=None):
    """[env, agent] of every configured env × agent (optionally only some agents)."""
    chosen = [a for a in AGENT_NAMES if agents is None or a in agents]
    return [[env, agent] for env in ENVS for agent in chosen]


def per_pair(pattern, agents=None):
    """``pattern`` (with {env} and {agent}) for every configured env × agent."""
    return [pattern.format(env=env, agent=agent) for env, agent in pairs(agents)]


def family_agents():
    """The agents the hyperparameter table reports."""
    return [agent for family in FAMILIES for agent in family[1:]]


def family_search_space():
    """Params: group label → searched values per hyperparameter (classical and quantum together)."""
    return {
        group: search_space(config, [classical, quantum])
        for group, classical, quantum in FAMILIES
    }


def curve_inputs(wildcards):
    """Named inputs of one env's training curves: each agent's selection and its runs' logs."""
    named = {}
    for agent in AGENT_NAMES:
        named[f"selection_{agent}"] = f"results/selected/{wildcards.env}/{agent}.json"
        named[f"logs_{agent}"] = candidate_files(
            wildcards.env, agent, "train_log.parquet"
        )
    return named


def curve_runs(wildcards):
    """Params: agent → run ids aligned with its ``logs_<agent>`` input."""
    return {
        agent: [run_id(cid, seed) for cid, seed in runs_of(wildcards.env, agent)]
        for agent in AGENT_NAMES
    }


def final_outputs(wildcards):
    """What ``all`` builds: the main table (Parquet and LaTeX), the hyperparameters, the figures."""
    outputs = [
        "results/tables/main_results.parquet",
        "results/paper/main_results.tex",
        "results/paper/trajectories.pdf",
        "results/paper/trajectories.png",
    ]
    if any(agent in AGENT_NAMES for agent in family_agents()):
        outputs.append("results/paper/hyperparams.tex")
    for env in ENVS:
        outputs += [
            f"results/paper/training_curves_{env}.pdf",
            f"results/paper/training_curves_{env}.png",
        ]
    return outputs


def hardware_outputs(wildcards):
    """The hardware rules' outputs (the list HARDWARE_OUTPUTS of hardware.smk) unless backend is none."""
    if config["hardware"]["backend"] == "none":
        return []
    return list(globals().get("HARDWARE_OUTPUTS", []))
