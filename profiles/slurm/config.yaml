# Snakemake profile for running the pipeline on a Slurm cluster:
#   snakemake --profile profiles/slurm --configfile config/search.yaml
# Run it on the login node (inside `tmux` or `screen`: it must outlive your session); every rule
# except the local ones becomes one `sbatch` job. What to set for your cluster is in
# docs/slurm.md; in short:
#   export SBATCH_ACCOUNT=<your account> SBATCH_PARTITION=<a partition>
# (Slurm's own variables: sbatch honours them too). Unset, the partition is the cluster's default
# and the account is guessed, which fails in plugin 2.8.0: set SBATCH_ACCOUNT if yours needs one.
# Per-rule mem_mb (MB), runtime (minutes) and cpus_per_task are under `set-resources` (training's are
# per agent in the config file); change them in a copy of this directory (`--profile path/to/copy`),
# as a --set-resources on the command line replaces the whole list below instead of adding to it.
__use_yte__: true
__definitions__:
  - import os

executor: slurm
# Jobs in the queue at once; many clusters cap jobs per user (ask: sacctmgr show qos).
jobs: 100
# Each failed job is submitted up to twice more; a training job that hit its time limit resumes from
# its checkpoint.pt, so every attempt continues the training instead of starting over.
retries: 2
# One failed run does not stop the other runs of the search.
keep-going: true
rerun-incomplete: true
printshellcmds: true
# Seconds to wait for a job's outputs to appear on the login node (shared file systems lag).
latency-wait: 60

# Job states come from squeue, which needs no accounting database (slurmdbd). The plugin's own
# default, sacct, never answers on clusters without accounting, and the workflow then waits forever.
# squeue sees a finished job only for MinJobAge seconds (`scontrol show config`, default 300), which
# must be at least 3 x the interval below; the plugin falls back to sacct when it is not.
slurm-status-command: squeue
slurm-init-seconds-before-status-checks: 40

default-resources:
  mem_mb: 1000
  runtime: 30
  cpus_per_task: 1
  ?if os.environ.get("SBATCH_PARTITION"):
    slurm_partition: ?repr(os.environ["SBATCH_PARTITION"])
  ?if os.environ.get("SBATCH_ACCOUNT"):
    slurm_account: ?repr(os.environ["SBATCH_ACCOUNT"])

# One Slurm job per training bundle: the bundle's train job, its runs' Q-tables and their validation
# back to back in one allocation (Snakemake groups the connected jobs of one group), and one per
# env x agent for select, qtable and evaluate (with several training seeds, also each seed's
# seed_qtable and evaluate_seed). The bundle rules (train_<env>_<agent>_<index>, one per bundle of
# the config) carry `group: run` themselves (workflow/rules/train.smk): a profile cannot name them.
# The search is then 189 + 15 + 13 jobs with the default train.bundle (1,911 + 15 + 13 with bundle 1)
# instead of some 4,000, and no run waits in the queue three times; the twin runs, copied by one
# local job per env x agent with their Q-tables and validation (workflow/rules/twins.smk), add none.
# A group's runtime is the sum of its rules' (docs/slurm.md).
groups:
  run_qtable: run
  validate: run
  select: pick
  qtable: pick
  evaluate: pick
  seed_qtable: pick
  evaluate_seed: pick
  # The ledger's variant runs (config/ablation.yaml): a variant's training and its Q-table in one job.
  ablation_train: ablation
  ablation_qtable: ablation

# mem_mb (MB), runtime (minutes) and cpus_per_task of each rule not covered by default-resources.
# Training is not here: its mem_mb and runtime are per agent, under `resources: train:` in the config
# file (config/search.yaml), scaled to a bundle's runs by the train rules (docs/slurm.md).
# Estimates until measured from the rules' benchmark files (results/benchmarks/<rule>/...).
set-resources:
  run_qtable:
    mem_mb: 2000
    runtime: 30
  ablation_qtable:
    mem_mb: 2000
    runtime: 30
  validate:
    mem_mb: 1000
    runtime: 15
  select:
    mem_mb: 2000
    runtime: 10
  qtable:
    mem_mb: 1000
    runtime: 5
  evaluate:
    mem_mb: 1000
    runtime: 15
  evaluate_seed:
    mem_mb: 1000
    runtime: 15
  aggregate:
    mem_mb: 2000
    runtime: 10
  render_main_table:
    mem_mb: 1000
    runtime: 10
  render_hyperparams:
    mem_mb: 1000
    runtime: 10
  render_trajectories:
    mem_mb: 2000
    runtime: 15
  render_training_curves:
    mem_mb: 2000
    runtime: 15
  hardware:
    mem_mb: 4000
    runtime: 120
  # 2,560 density-matrix circuits of 8 qubits: about 4 min and 1 GB on one core (measured).
  noisy_eval:
    mem_mb: 2000
    runtime: 30
    cpus_per_task: 2
