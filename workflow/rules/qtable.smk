# Q-tables (paper §III-D): one per trained run (validation plays it), and the selected run's one,
# copied with its selection record so the test episodes use exactly the validated table.
# The selected run is picked from the candidates' tables by the selection record, so the DAG is
# known before selection runs (no checkpoint).


rule run_qtable:
    """Convert one candidate run's network into its Q-table (paper §III-D)."""
    input:
        model=TRAINED.model,
    output:
        table=f"{RUN}/qtable.npz",
    log:
        "results/logs/run_qtable/{env}/{agent}/{cfg}/seed{seed}.log",
    benchmark:
        "results/benchmarks/run_qtable/{env}/{agent}/{cfg}/seed{seed}.tsv"
    priority: FOLLOW_UP_PRIORITY
    conda:
        "../envs/qspirl.yaml"
    threads: 1
    params:
        encoding_seed=config["qtable"]["encoding_seed"],
        encoding_draws=config["qtable"]["encoding_draws"],
        code=library_code("run_qtable.py"),
    script:
        "../scripts/run_qtable.py"


rule qtable:
    """The selected run's Q-table of an env × agent, picked from the candidates' by the selection record."""
    input:
        unpack(selected(rules.run_qtable.output.table, "tables")),
    output:
        table="results/qtables/{env}/{agent}.npz",
    log:
        "results/logs/qtable/{env}/{agent}.log",
    benchmark:
        "results/benchmarks/qtable/{env}/{agent}.tsv"
    priority: FOLLOW_UP_PRIORITY
    localrule: True
    conda:
        "../envs/qspirl.yaml"
    params:
        runs=candidate_runs(),
        code=library_code("export_qtable.py"),
    script:
        "../scripts/export_qtable.py"


rule seed_qtable:
    """The selected config's Q-table of another training seed, for the seed statistics."""
    input:
        unpack(selected(rules.run_qtable.output.table, "tables")),
    output:
        table="results/qtables/{env}/{agent}/seed{seed}.npz",
    log:
        "results/logs/seed_qtable/{env}/{agent}/seed{seed}.log",
    benchmark:
        "results/benchmarks/seed_qtable/{env}/{agent}/seed{seed}.tsv"
    priority: FOLLOW_UP_PRIORITY
    localrule: True
    conda:
        "../envs/qspirl.yaml"
    params:
        runs=candidate_runs(),
        code=library_code("export_qtable.py"),
    script:
        "../scripts/export_qtable.py"
