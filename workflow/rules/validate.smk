# Play every candidate run's Q-table greedily on the validation seeds (paper §III-C).


rule validate:
    """Play one candidate run's Q-table greedily on the validation seeds (paper §III-C)."""
    input:
        table=rules.run_qtable.output.table,
    output:
        episodes=f"{RUN}/val_episodes.parquet",
    log:
        "results/logs/validate/{env}/{agent}/{cfg}/seed{seed}.log",
    benchmark:
        "results/benchmarks/validate/{env}/{agent}/{cfg}/seed{seed}.tsv"
    priority: FOLLOW_UP_PRIORITY
    conda:
        "../envs/qspirl.yaml"
    threads: 1
    params:
        env_config=env_config,
        seeds=VALIDATION_SEEDS,
        seed_set="validation",
        code=library_code("play.py"),
    script:
        "../scripts/play.py"


rule run_test:
    """Play one candidate run's Q-table on the test seeds, for selection on the test split."""
    input:
        table=rules.run_qtable.output.table,
    output:
        episodes=f"{RUN}/test_episodes.parquet",
    log:
        "results/logs/run_test/{env}/{agent}/{cfg}/seed{seed}.log",
    benchmark:
        "results/benchmarks/run_test/{env}/{agent}/{cfg}/seed{seed}.tsv"
    priority: FOLLOW_UP_PRIORITY
    conda:
        "../envs/qspirl.yaml"
    threads: 1
    params:
        env_config=env_config,
        seeds=TEST_SEEDS,
        seed_set="test",
        code=library_code("play.py"),
    script:
        "../scripts/play.py"
