# The paper's full grid search (paper Table hyperparams), separately per environment and for the
# classical and quantum variant of each family: 540 spiking configs each for SNN and QSNN, three
# activations each for MLP and QMLP, one tabular agent: 3 × (540 + 540 + 3 + 3 + 1) = 3,261
# training runs, 1,911 of them trained (the others are twins, copied) in 189 bundles: about 40
# core-hours (docs/slurm.md). Meant for a cluster: snakemake --profile profiles/slurm --configfile config/search.yaml
# Everything else is as in config/config.yaml.

envs: [20, 30, 40]
agents: [qtable, mlp, snn, qmlp, qsnn]
env: {}
env_by_size: {}

train:
  episodes: 800

seeds:
  train: [1]
  validation: {first: 1000, count: 100}
  test: {first: 2000, count: 100}

selection:
  threshold: 0.95
  unit: config
  split: validation

evaluate:
  mask_invalid: false

ablation:
  variants: []

qtable:
  encoding_seed: 0
  encoding_draws: 1

candidates:
  qtable:
    - {}
  mlp: &dense_grid
    - activation: [relu, tanh, sigmoid]
  qmlp: *dense_grid
  snn: &spiking_grid
    - f_max: [20, 100, 200]
      num_steps: [5, 10, 15, 20, 30]
      dt: [0.01, 0.05, 0.1, 0.2]
      tau_mem: [0.01, 0.02, 0.04]
      tau_syn: [0.005, 0.01, 0.02]
  qsnn: *spiking_grid

figures:
  trajectory_agent: qsnn
  rolling_window: 50

resources:
  train:
    qtable: {mem_mb: 1000, runtime: 15}
    mlp: {mem_mb: 2000, runtime: 60}
    snn: {mem_mb: 2000, runtime: 120}
    qmlp: {mem_mb: 3000, runtime: 240}
    qsnn: {mem_mb: 3000, runtime: 480}

statistics:
  n_resamples: 10000
  seed: 0

report:
  engine: auto

hardware:
  env: 20
  agent: qsnn
  backend: fake_fez
  shots: 1024
  seed: 2000
