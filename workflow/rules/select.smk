# Choose the run an env × agent reports (paper §III-C): SR ≥ threshold, then the smallest path length,
# on the validation episodes (selection.split: test, on every candidate run's test episodes instead).
# The ranking: every candidate config in the rule's order, where the paper's selected configuration ranks.


include: "select_functions.smk"


rule select:
    """Choose the run an env × agent reports: SR above the threshold, then the shortest path."""
    input:
        episodes=selection_episodes(),
    output:
        selection="results/selected/{env}/{agent}.json",
    log:
        "results/logs/select/{env}/{agent}.log",
    benchmark:
        "results/benchmarks/select/{env}/{agent}.tsv"
    priority: FOLLOW_UP_PRIORITY
    localrule: True
    conda:
        "../envs/qspirl.yaml"
    params:
        runs=candidate_runs(),
        hparams=candidate_hparams,
        threshold=config["selection"]["threshold"],
        unit=config["selection"]["unit"],
        split=config["selection"]["split"],
        protocol=PROTOCOL,
        code=library_code("select_run.py"),
    script:
        "../scripts/select_run.py"


rule ranking:
    """Every candidate config of each env × agent in the selection rule's order, the paper's choice marked."""
    input:
        selections=per_pair(rules.select.output.selection),
    output:
        table="results/tables/ranking.parquet",
        tex="results/paper/ranking.tex",
    log:
        "results/logs/select/ranking.log",
    benchmark:
        "results/benchmarks/select/ranking.tsv"
    priority: FOLLOW_UP_PRIORITY
    localrule: True
    conda:
        "../envs/qspirl.yaml"
    params:
        pairs=pairs(),
        hparams=[CANDIDATES[(env, agent)] for env, agent in pairs()],
        paper=[PAPER_CHOICES[(env, agent)] for env, agent in pairs()],
        code=library_code("ranking.py"),
    script:
        "../scripts/ranking.py"
