# Train one agent on one environment with one candidate's hyperparameters and one run seed.
# The config id is part of the path, so a changed candidate is a new run; the resolved
# environment and training constants are params, so changing them reruns what they affect.
# An interrupted job resumes from checkpoint.pt in its run directory (not an output, so
# Snakemake keeps it when it cleans up the incomplete outputs).


include: "train_functions.smk"


rule train:
    """Train one agent on one env with one candidate's hyperparameters and one run seed."""
    output:
        model=f"{RUN}/model.pt",
        train_log=f"{RUN}/train_log.parquet",
        meta=f"{RUN}/meta.json",
    log:
        "results/logs/train/{env}/{agent}/{cfg}/seed{seed}.log",
    benchmark:
        "results/benchmarks/train/{env}/{agent}/{cfg}/seed{seed}.tsv"
    conda:
        "../envs/qspirl.yaml"
    threads: 1
    resources:
        mem_mb=train_budget("mem_mb"),
        runtime=train_budget("runtime"),
    params:
        hparams=run_hparams,
        env_config=env_config,
        train_config=TRAIN_CONFIG,
        code=library_code("train.py"),
    script:
        "../scripts/train.py"
