# Play every candidate run's Q-table greedily on the validation seeds (paper §III-C).


rule validate:
    input:
        table=rules.run_qtable.output.table,
    output:
        episodes=f"{RUN}/val_episodes.parquet",
    log:
        "results/logs/validate/{env}/{agent}/{cfg}/seed{seed}.log",
    benchmark:
        "results/benchmarks/validate/{env}/{agent}/{cfg}/seed{seed}.tsv"
    conda:
        "../envs/qspirl.yaml"
    threads: 1
    params:
        env_config=env_config,
        seeds=VALIDATION_SEEDS,
        seed_set="validation",
        mask_invalid=config["evaluate"]["mask_invalid"],
        code=library_code("play.py"),
    script:
        "../scripts/play.py"
