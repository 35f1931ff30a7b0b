# Play the selected Q-table greedily on the held-out test seeds (paper §III-E, §III-F), one row per episode.


rule evaluate:
    """Play the selected Q-table greedily on the held-out test seeds (paper §III-E, §III-F)."""
    input:
        table=rules.qtable.output.table,
    output:
        episodes="results/eval/{env}/{agent}.parquet",
    log:
        "results/logs/evaluate/{env}/{agent}.log",
    benchmark:
        "results/benchmarks/evaluate/{env}/{agent}.tsv"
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


rule evaluate_seed:
    """Play the selected config's Q-table of another training seed on the test seeds."""
    input:
        table=rules.seed_qtable.output.table,
    output:
        episodes="results/eval/{env}/{agent}/seed{seed}.parquet",
    log:
        "results/logs/evaluate_seed/{env}/{agent}/seed{seed}.log",
    benchmark:
        "results/benchmarks/evaluate_seed/{env}/{agent}/seed{seed}.tsv"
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
