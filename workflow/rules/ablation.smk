# The reproduction ledger (qspirl.pipeline.variants, config/ablation.yaml): each variant flips one switch
# from the default; those of the environment, training or network retrain the first candidate of
# every agent it names on every training seed, the conversion's one converts the default runs'
# models again; those variants are played on the test seeds, and the ledger rule compares each with
# the default runs (the main pipeline's, under results/runs), whose test episodes also serve the
# evaluation and selection variants (both protocols are in every test-episode file).


include: "ablation_functions.smk"


rule ablation_train:
    """Train the subject run of one ledger variant (a switch flipped from its default)."""
    output:
        model=f"{ABLATION_RUN}/model.pt",
        train_log=f"{ABLATION_RUN}/train_log.parquet",
        meta=f"{ABLATION_RUN}/meta.json",
    log:
        "results/logs/ablation_train/{variant}/{env}/{agent}/{cfg}/seed{seed}.log",
    benchmark:
        "results/benchmarks/ablation_train/{variant}/{env}/{agent}/{cfg}/seed{seed}.tsv"
    conda:
        "../envs/qspirl.yaml"
    threads: 1
    resources:
        mem_mb=train_budget("mem_mb"),
        runtime=train_budget("runtime"),
    params:
        runs=ablation_runs,
        env_config=lambda w: variant_env(config, int(w.env), VARIANTS[w.variant]),
        train_config=lambda w: variant_train(config, VARIANTS[w.variant]),
        code=library_code("train.py"),
    script:
        "../scripts/train.py"


rule ablation_qtable:
    """The Q-table of one ledger variant's run (its own model, or the default's re-converted)."""
    input:
        model=ablation_model,
    output:
        table=f"{ABLATION_RUN}/qtable.npz",
    log:
        "results/logs/ablation_qtable/{variant}/{env}/{agent}/{cfg}/seed{seed}.log",
    priority: FOLLOW_UP_PRIORITY
    conda:
        "../envs/qspirl.yaml"
    threads: 1
    params:
        encoding_seed=config["qtable"]["encoding_seed"],
        encoding_draws=ablation_draws,
        code=library_code("run_qtable.py"),
    script:
        "../scripts/run_qtable.py"


rule ablation_test:
    """Play one ledger variant's Q-table on the test seeds."""
    input:
        table=ablation_table,
    output:
        episodes=f"{ABLATION_RUN}/test_episodes.parquet",
    log:
        "results/logs/ablation_test/{variant}/{env}/{agent}/{cfg}/seed{seed}.log",
    priority: FOLLOW_UP_PRIORITY
    localrule: True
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


rule ledger:
    """The reproduction ledger: each switch's SR and SPL and their change from the default."""
    input:
        unpack(ledger_inputs),
    output:
        table="results/tables/ledger.parquet",
        tex="results/paper/ledger.tex",
    log:
        "results/logs/ledger.log",
    localrule: True
    conda:
        "../envs/qspirl.yaml"
    params:
        files=ledger_keys,
        code=library_code("ledger.py"),
    script:
        "../scripts/ledger.py"
