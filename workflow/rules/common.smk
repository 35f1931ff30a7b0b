# Values derived once from the validated config, the helpers of every stage's rules and what `all`
# builds; each stage's own input functions are in its <stage>_functions.smk, beside its rules.
# The config is expanded here, once: candidates of every env × agent, the environment of every size.
# The functions run as the DAG is built, once every rule file is read, so they name what a rule
# consumes as rules.<rule>.output (the rule files are included after this one).

import re
from dataclasses import asdict
from pathlib import Path

from qspirl.constants import AGENTS, protocol_of
from qspirl.pipeline.config import env_config_of, read_yaml, train_config_of
from qspirl.pipeline.plan import FOLLOW_UP_PRIORITY, RUN_DIR, Plan
from qspirl.pipeline.provenance import script_digest
from qspirl.pipeline.variants import BASELINE
from qspirl.report.latex_document import find_engine

# What the workflow builds for this config (qspirl.pipeline.plan): the functions below and in the
# <stage>_functions.smk files turn it into the rules' paths.
PLAN = Plan.of(config)
ENVS = PLAN.envs
AGENT_NAMES = PLAN.agents
TRAIN_SEEDS = PLAN.train_seeds
# The reported run of a selected config is its first training seed (select.select_run); when single runs
# compete (selection.unit: run) it is known only after selection, so every seed gets its own file.
REPORTED_SEED = PLAN.reported_seed
# (env, agent) → config id → hyperparameters, key-sorted, so reordering keys in the YAML triggers no rerun.
CANDIDATES = PLAN.candidates
# The config id of the paper's selected hyperparameters per env × agent, where this run searches it:
# the default config's candidate (the ranking table marks where it ranks).
PAPER_CHOICES = PLAN.paper_choices(
    read_yaml(Path(workflow.basedir) / "config" / "config.yaml")
)
ENV_CONFIGS = {env: env_config_of(config, env).to_dict() for env in ENVS}
TRAIN_CONFIG = asdict(train_config_of(config))
VALIDATION_SEEDS = PLAN.validation_seeds
TEST_SEEDS = PLAN.test_seeds
# Every evaluation plays both greedy protocols; selection and the headline numbers use this one.
PROTOCOL = protocol_of(config["evaluate"]["mask_invalid"])
RUN = f"results/{RUN_DIR}"
# The training jobs: each env × agent's runs in bundles of train.bundle (train.smk).
BUNDLES = PLAN.bundles()
# (env, agent) → each twin run → the run it copies (train.twins: copy; train.smk), where there are any.
TWINS = {
    (env, agent): twins
    for env, agent in PLAN.pairs()
    if (twins := PLAN.twins_of(env, agent))
}
# The ledger's variants (config ablation.variants) by name, and where their runs live.
VARIANTS = PLAN.variants
ABLATION_RUN = "results/ablation/{variant}/{env}/{agent}/{cfg}/seed{seed}"
HARDWARE_BACKEND = PLAN.backend
SCRIPTS = Path(workflow.basedir) / "workflow" / "scripts"
# Found when the DAG is built, where Snakemake runs: the report rules are local rules.
REPORT_ENGINE = find_engine(config["report"]["engine"])


wildcard_constraints:
    variant="|".join(re.escape(name) for name in [BASELINE, *VARIANTS]),
    env=r"\d+",
    agent="|".join(AGENTS),
    cfg=r"[A-Za-z0-9.+_-]+",
    seed=r"\d+",
    backend=r"[A-Za-z0-9_]+",


def library_code(script):
    """Params: digest of the qspirl code that workflow/scripts/``script`` executes: changing it reruns the rule."""
    return script_digest(SCRIPTS / script)


def runs_of(env, agent, seed=None):
    """(config id, training seed) of every candidate run of an env × agent (Plan.runs_of)."""
    return PLAN.runs_of(env, agent, seed)


def candidate_files(env, agent, pattern, seed=None):
    """``pattern`` (a run's output, e.g. TRAINED.model) of every candidate run, aligned with ``runs_of``."""
    return [
        pattern.format(env=env, agent=agent, cfg=cid, seed=run_seed)
        for cid, run_seed in runs_of(env, agent, seed)
    ]


def run_files(pattern):
    """Input function: ``pattern`` of every candidate run of the job's env × agent."""
    return lambda wildcards: candidate_files(wildcards.env, wildcards.agent, pattern)


def candidate_runs(env=None, agent=None):
    """Params: [config id, seed] of the candidate runs of an env × agent (the job's where not given).

    Aligned with ``run_files`` and ``selected``: of the job's training seed when it has one.
    """

    def runs(wildcards):
        return [
            [cid, run_seed]
            for cid, run_seed in runs_of(
                wildcards.env if env is None else env,
                wildcards.agent if agent is None else agent,
                wildcards.get("seed"),
            )
        ]

    return runs


def selected(pattern, key, env=None, agent=None, suffix=""):
    """Input function: what a rule needs to take the selected run's ``pattern`` of an env × agent.

    The one place that names the winner's files. The winner is known only once the select rule
    has run, so the job gets, as named inputs, ``selection<suffix>`` (the select rule's record)
    and ``<key><suffix>`` (``pattern`` of every candidate run, aligned with ``candidate_runs``; of
    the job's training seed when it has one), and its script picks the winner's file by the
    record with ``qspirl.evaluation.selection.winner_file``. ``env`` and ``agent`` default to the job's; qtable,
    seed_qtable, render_training_curves and hardware use it.
    """

    def inputs(wildcards):
        env_ = wildcards.env if env is None else env
        agent_ = wildcards.agent if agent is None else agent
        return {
            f"selection{suffix}": rules.select.output.selection.format(
                env=env_, agent=agent_
            ),
            f"{key}{suffix}": candidate_files(
                env_, agent_, pattern, wildcards.get("seed")
            ),
        }

    return inputs


def env_config(wildcards):
    """Params: the resolved environment constants of the job's size."""
    return ENV_CONFIGS[int(wildcards.env)]


def pairs(agents=None):
    """[env, agent] of every configured env × agent (optionally only some agents; Plan.pairs)."""
    return PLAN.pairs(agents)


def per_pair(pattern, agents=None):
    """``pattern`` (with {env} and {agent}) for every configured env × agent."""
    return [pattern.format(env=env, agent=agent) for env, agent in pairs(agents)]


def final_outputs(wildcards):
    """What ``all`` builds: the tables (Parquet and LaTeX), the hyperparameters, the figures."""
    outputs = [
        rules.aggregate.output.table,
        rules.render_main_table.output.tex,
        rules.render_trajectories.output.pdf,
        rules.render_trajectories.output.png,
        rules.seed_summary.output.summary,
        rules.seed_summary.output.tex,
    ]
    for table in (rules.compare_agents, rules.versus_paper, rules.paper_claims):
        outputs += [table.output.table, table.output.tex]
    if PLAN.hyperparams_table:
        outputs.append(rules.render_hyperparams.output.tex)
    outputs.append(rules.render_fixed_hyperparams.output.tex)
    if PLAN.seed_study:
        outputs += [
            rules.render_seed_study.output.pdf,
            rules.render_seed_study.output.png,
        ]
    for env in ENVS:
        curves = rules.render_training_curves.output
        outputs += [curves.pdf.format(env=env), curves.png.format(env=env)]
    if PLAN.ledger:
        outputs += [rules.ledger.output.table, rules.ledger.output.tex]
    if PLAN.search:
        outputs += [rules.ranking.output.table, rules.ranking.output.tex]
    return outputs
