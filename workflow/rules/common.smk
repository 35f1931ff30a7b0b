# Values derived once from the validated config, and the input functions every rule file uses.
# The config is expanded here, once: candidates of every env × agent, the environment of every size.
# The functions run as the DAG is built, once every rule file is read, so they name what a rule
# consumes as rules.<rule>.output (the rule files are included after this one).

import re
from dataclasses import asdict
from pathlib import Path

from qspirl.constants import AGENTS, protocol_of
from qspirl.hardware.backend_names import hardware_for
from qspirl.pipeline.config import (
    candidates,
    env_config_of,
    search_space,
    seed_list,
    train_config_of,
)
from qspirl.pipeline.provenance import script_digest
from qspirl.pipeline.validation import ablation_variants
from qspirl.pipeline.variants import (
    BASELINE,
    subject,
    variant_env,
    variant_hparams,
    variant_train,
)
from qspirl.report.latex_document import find_engine
from qspirl.report.tables import FAMILIES

ENVS = [int(size) for size in config["envs"]]
AGENT_NAMES = list(config["agents"])
TRAIN_SEEDS = [int(seed) for seed in config["seeds"]["train"]]
# The reported run of a selected config is its first training seed (select.select_run); when single
# runs compete (selection.unit: run) it is known only after selection, so every seed gets its own file.
REPORTED_SEED = TRAIN_SEEDS[0] if config["selection"]["unit"] == "config" else None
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
# Every evaluation plays both greedy protocols; selection and the headline numbers use this one.
PROTOCOL = protocol_of(config["evaluate"]["mask_invalid"])
RUN = "results/runs/{env}/{agent}/{cfg}/seed{seed}"
# The ledger's variants (config ablation.variants) by name, and where their runs live.
VARIANTS = {variant.name: variant for variant in ablation_variants(config)}
ABLATION_RUN = "results/ablation/{variant}/{env}/{agent}/{cfg}/seed{seed}"
HARDWARE_BACKEND = config["hardware"]["backend"]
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


def hardware_params(wildcards):
    """Params: the hardware section for the job's backend (refused for a bad name or a missing token)."""
    return hardware_for(config["hardware"], wildcards.backend)


def runs_of(env, agent, seed=None):
    """(config id, training seed) of every candidate run of an env × agent, in a stable order.

    With ``seed``, only the candidate configs' runs with that training seed.
    """
    return [
        (cid, run_seed)
        for cid in CANDIDATES[(int(env), agent)]
        for run_seed in TRAIN_SEEDS
        if seed is None or run_seed == int(seed)
    ]


def candidate_files(env, agent, pattern, seed=None):
    """``pattern`` (a run's output, e.g. rules.train.output.model) of every candidate run, aligned with ``runs_of``."""
    return [
        pattern.format(env=env, agent=agent, cfg=cid, seed=run_seed)
        for cid, run_seed in runs_of(env, agent, seed)
    ]


def run_files(pattern):
    """Input function: ``pattern`` of every candidate run of the job's env × agent."""
    return lambda wildcards: candidate_files(wildcards.env, wildcards.agent, pattern)


def selection_episodes():
    """Input function of the select rule, every candidate run's episodes on the selection split's seeds."""
    if config["selection"]["split"] == "test":
        return run_files(rules.run_test.output.episodes)
    return run_files(rules.validate.output.episodes)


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


def seed_episodes(env, agent, seed):
    """Test episodes of the selected config's run with training ``seed`` (the reported one: rule evaluate's)."""
    if REPORTED_SEED is not None and int(seed) == REPORTED_SEED:
        return rules.evaluate.output.episodes.format(env=env, agent=agent)
    return rules.evaluate_seed.output.episodes.format(env=env, agent=agent, seed=seed)


def seed_keys():
    """[env, agent, training seed] of every selected config's every run."""
    return [[env, agent, seed] for env, agent in pairs() for seed in TRAIN_SEEDS]


def seed_episode_files():
    """The test episodes of every selected config's every run, aligned with ``seed_keys``."""
    return [seed_episodes(env, agent, seed) for env, agent, seed in seed_keys()]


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
        logs = selected(
            rules.train.output.train_log, "logs", agent=agent, suffix=f"_{agent}"
        )
        named |= logs(wildcards)
    return named


def curve_runs(wildcards):
    """Params: agent → [config id, seed] of its runs, aligned with its ``logs_<agent>`` input (``selected``)."""
    return {
        agent: [[cid, seed] for cid, seed in runs_of(wildcards.env, agent)]
        for agent in AGENT_NAMES
    }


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
    if any(agent in AGENT_NAMES for agent in family_agents()):
        outputs.append(rules.render_hyperparams.output.tex)
    outputs.append(rules.render_fixed_hyperparams.output.tex)
    if len(TRAIN_SEEDS) > 1:
        outputs += [
            rules.render_seed_study.output.pdf,
            rules.render_seed_study.output.png,
        ]
    for env in ENVS:
        curves = rules.render_training_curves.output
        outputs += [curves.pdf.format(env=env), curves.png.format(env=env)]
    if VARIANTS:
        outputs += [rules.ledger.output.table, rules.ledger.output.tex]
    return outputs


def ablation_table(wildcards):
    """Input of a variant's test episodes: its own Q-table if it retrains or converts, else the default run's."""
    variant = VARIANTS.get(wildcards.variant)
    own = variant is not None and (variant.trains or variant.converts)
    table = rules.ablation_qtable.output.table if own else rules.run_qtable.output.table
    return table.format(**wildcards)


def ablation_model(wildcards):
    """Input of a variant's Q-table: its own model if it retrains, else (a conversion variant) the default run's."""
    variant = VARIANTS[wildcards.variant]
    model = (
        rules.ablation_train.output.model
        if variant.trains
        else rules.train.output.model
    )
    return model.format(**wildcards)


def ablation_draws(wildcards):
    """Params: the encoding draws of a variant's Q-table (its own for a conversion variant)."""
    variant = VARIANTS[wildcards.variant]
    if variant.switch == "qtable.encoding_draws":
        return int(variant.value)
    return config["qtable"]["encoding_draws"]


def ledger_keys(wildcards=None):
    """Params: [variant, env, agent, seed] of every test-episode file, [env, agent, seed] of every validation one."""
    test, validation = [], []
    for env in ENVS:
        for agent in AGENT_NAMES:
            for seed in TRAIN_SEEDS:
                test.append([BASELINE, env, agent, seed])
                validation.append([env, agent, seed])
                for name, variant in VARIANTS.items():
                    if agent in variant.agents and variant.tested:
                        test.append([name, env, agent, seed])
    return {"test": test, "validation": validation}


def ledger_inputs(wildcards):
    """Named inputs of the ledger: test episodes of every variant's runs, validation of the default's."""
    keys = ledger_keys()
    test = [
        rules.ablation_test.output.episodes.format(
            variant=name,
            env=env,
            agent=agent,
            cfg=subject(config, env, agent)[0],
            seed=seed,
        )
        for name, env, agent, seed in keys["test"]
    ]
    validation = [
        rules.validate.output.episodes.format(
            env=env, agent=agent, cfg=subject(config, env, agent)[0], seed=seed
        )
        for env, agent, seed in keys["validation"]
    ]
    return {"test": test, "validation": validation}


def hardware_inputs(wildcards):
    """Named inputs of the hardware rules (hardware.smk): the selected QSNN's Q-table and selection, and
    every candidate's model; none when skipped."""
    if not HARDWARE_CONFIGURED or HARDWARE_BACKEND == "none":
        return {}
    models = selected(rules.train.output.model, "models", HARDWARE_ENV, HARDWARE_AGENT)
    table = rules.qtable.output.table.format(env=HARDWARE_ENV, agent=HARDWARE_AGENT)
    return {"table": table, **models(wildcards)}


def hardware_outputs(wildcards):
    """The hardware rules' outputs and their figures (HARDWARE_OUTPUTS of hardware.smk, HARDWARE_FIGURES
    of hardware_figures.smk) unless backend is none."""
    return [] if HARDWARE_BACKEND == "none" else [*HARDWARE_OUTPUTS, *HARDWARE_FIGURES]


def report_files():
    """What the report source always reads (results/paper/): input name → file."""
    return {
        "numbers": rules.numbers.output.tex,
        "main_results": rules.render_main_table.output.tex,
        "seed_summary": rules.seed_summary.output.tex,
        "agent_comparison": rules.compare_agents.output.tex,
        "vs_paper": rules.versus_paper.output.tex,
        "paper_claims": rules.paper_claims.output.tex,
        "trajectories": rules.render_trajectories.output.pdf,
        "fixed_hyperparams": rules.render_fixed_hyperparams.output.tex,
        **{
            f"training_curves_{env}": rules.render_training_curves.output.pdf.format(
                env=env
            )
            for env in ENVS
        },
    }


def report_optional():
    """The report's optional sections: name → the files it reads, there when ``all`` builds them."""
    backend = {"backend": HARDWARE_BACKEND}
    return {
        "hyperparams": [rules.render_hyperparams.output.tex],
        "seeds": [rules.render_seed_study.output.pdf],
        "hardware": [
            EPISODE_OUTPUTS["tex"].format(**backend),
            EPISODE_OUTPUTS["pdf"].format(**backend),
        ],
        "circuit": [
            CIRCUIT_OUTPUTS["pdf"].format(**backend),
            CIRCUIT_OUTPUTS["metrics"].format(**backend),
        ],
        "noisy": [
            NOISY_OUTPUTS["tex"].format(**backend),
            NOISY_FIGURE_OUTPUTS["pdf"].format(**backend),
        ],
        "ledger": [rules.ledger.output.tex],
    }


def report_sections(wildcards):
    """Params: the optional report sections (qspirl.report.latex_document) whose files ``all`` builds."""
    built = set(final_outputs(wildcards)) | set(hardware_outputs(wildcards))
    return [name for name, files in report_optional().items() if set(files) <= built]


def report_inputs(wildcards):
    """Named inputs of the report source: the source, and every file it reads in this run."""
    named = {"source": "workflow/report/reproduction.tex", **report_files()}
    optional = report_optional()
    for section in report_sections(wildcards):
        named |= {Path(path).stem: path for path in optional[section]}
    return named


def number_inputs(wildcards):
    """Named inputs of the report's macros: the tables, and the hardware ones when reported."""
    named = {
        "main": rules.aggregate.output.table,
        "comparison": rules.compare_agents.output.table,
        "versus": rules.versus_paper.output.table,
        "claims": rules.paper_claims.output.table,
    }
    sections = report_sections(wildcards)
    if "hardware" in sections:
        named["hardware"] = EPISODE_OUTPUTS["metrics"].format(backend=HARDWARE_BACKEND)
    if "noisy" in sections:
        named["noisy"] = NOISY_OUTPUTS["summary"].format(backend=HARDWARE_BACKEND)
    if "circuit" in sections:
        named["circuit"] = CIRCUIT_OUTPUTS["metrics"].format(backend=HARDWARE_BACKEND)
    return named


def report_outputs(wildcards):
    """What ``all`` asks of the report: its source and status, and the PDF when a TeX engine was found."""
    outputs = [rules.report_source.output.tex, rules.report_source.output.status]
    return outputs + ([rules.report_pdf.output.pdf] if REPORT_ENGINE else [])
