# Every rule and every agent on tiny budgets, for CI and for trying the workflow in minutes:
#   snakemake --cores 2 --configfile config/smoke.yaml
# Two candidates for MLP and SNN so that selection really chooses, and a twin of one SNN candidate
# (train.twins). Six episodes pass learning_starts, so the DQN update path runs; nothing reaches
# SR 0.95 on so little training, so the below-threshold branch of the selection (and its mark in
# the tables) runs too.

envs: [20]
agents: [qtable, mlp, snn, qmlp, qsnn]
env: {}
env_by_size: {}

train:
  episodes: 6
  learning_starts: 20
  batch_size: 16
  target_sync: 25
  checkpoint_every: 2

seeds:
  train: [1]
  validation: {first: 1000, count: 5}
  test: {first: 2000, count: 5}

selection:
  threshold: 0.95
  unit: config
  split: validation

evaluate:
  mask_invalid: false

# Every switch of the ledger flipped once, on the cheapest agent it applies to.
ablation:
  variants:
    - {switch: env.layout, value: uniform, agents: [qtable]}
    - {switch: env.obstacle_distance, value: before_move, agents: [qtable]}
    - {switch: env.goal_step_penalty, value: true, agents: [qtable]}
    - {switch: train.episode_seeds, value: per_run, agents: [qtable]}
    - {switch: train.tau_schedule, value: per_episode, agents: [qtable]}
    - {switch: train.explore_valid_only, value: false, agents: [qtable]}
    - {switch: train.tabular_lr, value: 0.1, agents: [qtable]}
    - {switch: train.spike_replay, value: fresh, agents: [snn]}
    - {switch: hparams.neuron, value: exact, agents: [snn]}
    - {switch: hparams.norse_reset, value: detached, agents: [snn]}
    - {switch: hparams.init, value: firing, agents: [snn]}
    - {switch: hparams.readout, value: max, agents: [snn]}
    - {switch: hparams.scaling_init, value: ones, agents: [qmlp]}
    - {switch: qtable.encoding_draws, value: 10, agents: [snn]}
    - {switch: evaluate.mask_invalid, value: true}
    - {switch: selection.unit, value: run, agents: [qtable, mlp]}
    - {switch: selection.split, value: test, agents: [qtable, mlp]}

qtable:
  encoding_seed: 0
  encoding_draws: 1

candidates:
  qtable:
    - {}
  mlp:
    - activation: [relu, tanh]
  qmlp:
    - {activation: relu}
  snn:
    - f_max: 100
      num_steps: [5, 10]
      dt: 0.2
      tau_mem: 0.02
      tau_syn: 0.01
    # f_max·Δt = 20 as the first candidate's at T = 5: its twin, copied, not trained (train.twins).
    - {f_max: 200, num_steps: 5, dt: 0.1, tau_mem: 0.02, tau_syn: 0.01}
  qsnn:
    - {f_max: 100, num_steps: 5, dt: 0.1, tau_mem: 0.04, tau_syn: 0.01}

figures:
  trajectory_agent: qsnn
  rolling_window: 2

resources:
  train:
    qtable: {mem_mb: 500, runtime: 5}
    mlp: {mem_mb: 1000, runtime: 5}
    snn: {mem_mb: 1000, runtime: 5}
    qmlp: {mem_mb: 1000, runtime: 5}
    qsnn: {mem_mb: 1000, runtime: 5}

statistics:
  n_resamples: 2000
  seed: 0

report:
  engine: auto

hardware:
  env: 20
  agent: qsnn
  backend: fake_fez
  shots: 128
  seed: 2000
  max_steps: 10
  # 64 of the 2560 states through the noisy evaluation: seconds on fake_fez instead of minutes.
  noisy_eval_states: 64
