# Train the runs of the config, a bundle of them per job (docs/pipeline.md): the runs of one
# env × agent that share every shape-giving hyperparameter, at most train.bundle of them, train in
# one process (qspirl.training.trainer.train_bundle), each into its own run directory
# results/runs/{env}/{agent}/{cfg}/seed{seed}, which every later rule reads as one run's job wrote it.
# A rule's outputs must share its wildcards, so each bundle is a rule of its own, train_<name>
# (Plan.bundles): its params name its runs, so a bundle whose runs change reruns. The config id is
# part of a run's path, so a changed candidate is a new run; the resolved environment and training
# constants are params, so changing them reruns what they affect. An interrupted job resumes from
# its checkpoint (in its first run's directory; not an output, so Snakemake keeps it when it cleans
# up the incomplete outputs); the bundles that hold one go first, then the longest
# (bundle_priority). The group puts a bundle, its runs' Q-tables and their validation in one Slurm
# job (profiles/slurm, docs/slurm.md).

from types import SimpleNamespace


include: "train_functions.smk"


# A run's three files, which its bundle's job writes and the later rules read.
TRAINED = SimpleNamespace(
    model=f"{RUN}/model.pt",
    train_log=f"{RUN}/train_log.parquet",
    meta=f"{RUN}/meta.json",
)

for bundle in BUNDLES:

    rule:
        """Train one bundle of runs of one env × agent, each into its run directory."""
        name:
            f"train_{bundle.name}"
        output:
            bundle_outputs(bundle),
        log:
            f"results/logs/train/{bundle.env}/{bundle.agent}/bundle{bundle.index:03d}.log",
        benchmark:
            f"results/benchmarks/train/{bundle.env}/{bundle.agent}/bundle{bundle.index:03d}.tsv"
        priority: bundle_priority(bundle)
        group:
            "run"
        conda:
            "../envs/qspirl.yaml"
        threads: 1
        resources:
            mem_mb=bundle_budget_of(bundle, "mem_mb"),
            runtime=bundle_budget_of(bundle, "runtime"),
        params:
            runs=bundle_runs(bundle),
            env_config=ENV_CONFIGS[bundle.env],
            train_config=TRAIN_CONFIG,
            code=library_code("train.py"),
        script:
            "../scripts/train.py"
