# Values derived once from the validated config, and the input functions every rule file uses.
# The config is expanded here, once: candidates of every env × agent, the environment of every size.

import re
from dataclasses import asdict
from pathlib import Path

from snakemake.logging import logger

from qspirl.ablation import (
    BASELINE,
    subject,
    variant_env,
    variant_hparams,
    variant_train,
)
from qspirl.config import (
    ablation_variants,
    candidates,
    env_config_of,
    hardware_for,
    search_space,
    seed_list,
    train_config_of,
)
from qspirl.document import find_engine
from qspirl.models import AGENTS
from qspirl.provenance import script_digest
from qspirl.report import FAMILIES
from qspirl.select import run_id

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
RUN = "results/runs/{env}/{agent}/{cfg}/seed{seed}"
# The ledger's variants (config ablation.variants) by name, and where their runs live.
VARIANTS = {variant.name: variant for variant in ablation_variants(config)}
ABLATION_RUN = "results/ablation/{variant}/{env}/{agent}/{cfg}/seed{seed}"
HARDWARE_RULES = Path(workflow.basedir) / "workflow" / "rules" / "hardware.smk"
HARDWARE_BACKEND = config["hardware"]["backend"]
SCRIPTS = Path(workflow.basedir) / "workflow" / "scripts"
# Found when the DAG is built, where Snakemake runs: the report rules are local rules.
REPORT_ENGINE = find_engine(config["report"]["engine"])
# What the report source reads (results/paper/): always, and per optional section.
REPORT_FILES = {
    name: f"results/paper/{name}.tex"
    for name in (
        "numbers",
        "main_results",
        "seed_summary",
        "agent_comparison",
        "vs_paper",
        "paper_claims",
    )
} | {"trajectories": "results/paper/trajectories.pdf"}
REPORT_OPTIONAL = {
    "hyperparams": ["results/paper/hyperparams.tex"],
    "hardware": [
        f"results/paper/hardware_{HARDWARE_BACKEND}.tex",
        f"results/paper/hardware_trajectory_{HARDWARE_BACKEND}.pdf",
    ],
    "noisy": [f"results/paper/noisy_eval_{HARDWARE_BACKEND}.tex"],
    "ledger": ["results/paper/ledger.tex"],
}

if config["hardware"]["backend"] != "none" and not HARDWARE_RULES.exists():
    logger.warning(
        f"hardware.backend is {config['hardware']['backend']!r} but {HARDWARE_RULES} does not "
        "exist yet; the hardware outputs are skipped"
    )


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


def seed_run_files(name):
    """Input function: file ``name`` of every candidate config's run with the job's training seed."""
    return lambda wildcards: [
        f"{RUN}/{name}".format(
            env=wildcards.env, agent=wildcards.agent, cfg=cid, seed=wildcards.seed
        )
        for cid in CANDIDATES[(int(wildcards.env), wildcards.agent)]
    ]


def seed_candidate_runs(wildcards):
    """Params: [config id, seed] of every candidate run with the job's seed, aligned with ``seed_run_files``."""
    return [
        [cid, int(wildcards.seed)]
        for cid in CANDIDATES[(int(wildcards.env), wildcards.agent)]
    ]


def seed_episodes(env, agent, seed):
    """Test episodes of the selected config's run with training ``seed`` (the reported one: eval/{env}/{agent})."""
    if REPORTED_SEED is not None and int(seed) == REPORTED_SEED:
        return f"results/eval/{env}/{agent}.parquet"
    return f"results/eval/{env}/{agent}/seed{seed}.parquet"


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
    """What ``all`` builds: the tables (Parquet and LaTeX), the hyperparameters, the figures."""
    outputs = [
        "results/tables/main_results.parquet",
        "results/paper/main_results.tex",
        "results/paper/trajectories.pdf",
        "results/paper/trajectories.png",
    ]
    for table in ("seed_summary", "agent_comparison", "vs_paper", "paper_claims"):
        outputs += [f"results/tables/{table}.parquet", f"results/paper/{table}.tex"]
    if any(agent in AGENT_NAMES for agent in family_agents()):
        outputs.append("results/paper/hyperparams.tex")
    outputs.append("results/paper/fixed_hyperparams.tex")
    if len(TRAIN_SEEDS) > 1:
        outputs += ["results/paper/seed_study.pdf", "results/paper/seed_study.png"]
    for env in ENVS:
        outputs += [
            f"results/paper/training_curves_{env}.pdf",
            f"results/paper/training_curves_{env}.png",
        ]
    if VARIANTS:
        outputs += ["results/tables/ledger.parquet", "results/paper/ledger.tex"]
    return outputs


def ablation_table(wildcards):
    """Input of a variant's test episodes: its own Q-table if it retrains, else the default run's."""
    variant = VARIANTS.get(wildcards.variant)
    pattern = ABLATION_RUN if variant is not None and variant.trains else RUN
    return f"{pattern}/qtable.npz".format(**wildcards)


def ablation_mask(wildcards):
    """Params: whether a variant's test episodes are greedy over the valid actions only."""
    variant = VARIANTS.get(wildcards.variant)
    if variant is not None and variant.switch == "evaluate.mask_invalid":
        return bool(variant.value)
    return config["evaluate"]["mask_invalid"]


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
        f"{ABLATION_RUN}/test_episodes.parquet".format(
            variant=name,
            env=env,
            agent=agent,
            cfg=subject(config, env, agent)[0],
            seed=seed,
        )
        for name, env, agent, seed in keys["test"]
    ]
    validation = [
        f"{RUN}/val_episodes.parquet".format(
            env=env, agent=agent, cfg=subject(config, env, agent)[0], seed=seed
        )
        for env, agent, seed in keys["validation"]
    ]
    return {"test": test, "validation": validation}


def hardware_outputs(wildcards):
    """The hardware rules' outputs and their figures (HARDWARE_OUTPUTS of hardware.smk, HARDWARE_FIGURES
    of hardware_figures.smk) unless backend is none."""
    if config["hardware"]["backend"] == "none":
        return []
    return [
        *globals().get("HARDWARE_OUTPUTS", []),
        *globals().get("HARDWARE_FIGURES", []),
    ]


def report_sections(wildcards):
    """Params: the optional report sections (qspirl.document) whose files ``all`` builds."""
    built = set(final_outputs(wildcards)) | set(hardware_outputs(wildcards))
    return [name for name, files in REPORT_OPTIONAL.items() if set(files) <= built]


def report_inputs(wildcards):
    """Named inputs of the report source: the source, and every file it reads in this run."""
    named = {"source": "workflow/report/reproduction.tex", **REPORT_FILES}
    for section in report_sections(wildcards):
        named |= {Path(path).stem: path for path in REPORT_OPTIONAL[section]}
    return named


def number_inputs(wildcards):
    """Named inputs of the report's macros: the tables, and the hardware ones when reported."""
    named = {
        "main": "results/tables/main_results.parquet",
        "comparison": "results/tables/agent_comparison.parquet",
        "versus": "results/tables/vs_paper.parquet",
        "claims": "results/tables/paper_claims.parquet",
    }
    sections = report_sections(wildcards)
    if "hardware" in sections:
        named["hardware"] = f"results/hardware/{HARDWARE_BACKEND}/metrics.json"
    if "noisy" in sections:
        named["noisy"] = f"results/tables/noisy_eval_{HARDWARE_BACKEND}.parquet"
    return named


def report_outputs(wildcards):
    """What ``all`` asks of the report: its source and status, and the PDF when a TeX engine was found."""
    outputs = ["results/paper/report.tex", "results/paper/report_status.json"]
    return outputs + (["results/paper/report.pdf"] if REPORT_ENGINE else [])
