# The paper's tables and figures, each from one rule and one script (results/paper/).


include: "render_functions.smk"


rule render_main_table:
    """The main results table in LaTeX (the paper's main table)."""
    input:
        table=rules.aggregate.output.table,
    output:
        tex=report(
            "results/paper/main_results.tex",
            caption="../report/main_results.rst",
            category="Tables",
        ),
    log:
        "results/logs/render/main_results.log",
    benchmark:
        "results/benchmarks/render/main_results.tsv"
    localrule: True
    conda:
        "../envs/qspirl.yaml"
    params:
        threshold=config["selection"]["threshold"],
        code=library_code("render_main_table.py"),
    script:
        "../scripts/render_main_table.py"


rule render_hyperparams:
    """The selected hyperparameters per env × agent and the values searched, in LaTeX."""
    input:
        selections=per_pair(rules.select.output.selection, family_agents()),
    output:
        tex=report(
            "results/paper/hyperparams.tex",
            caption="../report/hyperparams.rst",
            category="Tables",
        ),
    log:
        "results/logs/render/hyperparams.log",
    benchmark:
        "results/benchmarks/render/hyperparams.tsv"
    localrule: True
    conda:
        "../envs/qspirl.yaml"
    params:
        envs=ENVS,
        pairs=pairs(family_agents()),
        search=family_search_space(config),
        threshold=config["selection"]["threshold"],
        code=library_code("render_hyperparams.py"),
    script:
        "../scripts/render_hyperparams.py"


rule render_trajectories:
    """The figure of one test episode's trajectory per agent on each env."""
    input:
        episodes=expand(
            rules.evaluate.output.episodes,
            env=ENVS,
            agent=config["figures"]["trajectory_agent"],
        ),
    output:
        pdf="results/paper/trajectories.pdf",
        png=report(
            "results/paper/trajectories.png",
            caption="../report/trajectories.rst",
            category="Figures",
        ),
    log:
        "results/logs/render/trajectories.log",
    benchmark:
        "results/benchmarks/render/trajectories.tsv"
    localrule: True
    conda:
        "../envs/qspirl.yaml"
    params:
        agent=config["figures"]["trajectory_agent"],
        env_configs=[ENV_CONFIGS[env] for env in ENVS],
        protocol=PROTOCOL,
        code=library_code("render_trajectories.py"),
    script:
        "../scripts/render_trajectories.py"


rule render_training_curves:
    """The training curves of one env: each agent's selected run's return per episode."""
    input:
        unpack(curve_inputs),
    output:
        pdf="results/paper/training_curves_{env}.pdf",
        png=report(
            "results/paper/training_curves_{env}.png",
            caption="../report/training_curves.rst",
            category="Figures",
            subcategory="Training curves",
        ),
    log:
        "results/logs/render/training_curves_{env}.log",
    benchmark:
        "results/benchmarks/render/training_curves_{env}.tsv"
    localrule: True
    conda:
        "../envs/qspirl.yaml"
    params:
        agents=AGENT_NAMES,
        runs=curve_runs,
        window=config["figures"]["rolling_window"],
        code=library_code("render_training_curves.py"),
    script:
        "../scripts/render_training_curves.py"


rule render_fixed_hyperparams:
    """The paper's fixed-hyperparameter table (its Table III) from the config alone, defaults filled in."""
    output:
        tex=report(
            "results/paper/fixed_hyperparams.tex",
            caption="../report/fixed_hyperparams.rst",
            category="Tables",
        ),
    log:
        "results/logs/render/fixed_hyperparams.log",
    benchmark:
        "results/benchmarks/render/fixed_hyperparams.tsv"
    localrule: True
    conda:
        "../envs/qspirl.yaml"
    params:
        train=TRAIN_CONFIG,
        env_configs=[ENV_CONFIGS[env] for env in ENVS],
        hparams={
            agent: [
                hparams
                for env in ENVS
                for hparams in CANDIDATES[(env, agent)].values()
            ]
            for agent in AGENT_NAMES
        },
        code=library_code("render_fixed_hyperparams.py"),
    script:
        "../scripts/render_fixed_hyperparams.py"


rule render_seed_study:
    """The seed study figure: every training seed's SR and SPL, their mean and interval (several seeds)."""
    input:
        metrics="results/tables/seed_metrics.parquet",
        summary="results/tables/seed_summary.parquet",
    output:
        pdf="results/paper/seed_study.pdf",
        png=report(
            "results/paper/seed_study.png",
            caption="../report/seed_study.rst",
            category="Figures",
        ),
    log:
        "results/logs/render/seed_study.log",
    benchmark:
        "results/benchmarks/render/seed_study.tsv"
    localrule: True
    conda:
        "../envs/qspirl.yaml"
    params:
        protocol=PROTOCOL,
        code=library_code("render_seed_study.py"),
    script:
        "../scripts/render_seed_study.py"
