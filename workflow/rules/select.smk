# Choose the run an env × agent reports (paper §III-C): SR ≥ threshold, then the smallest path length,
# on the validation episodes (selection.split: test, on every candidate run's test episodes instead).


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
