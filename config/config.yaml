# The default configuration: the paper's experiment with its selected hyperparameters as the only
# candidates (paper Table hyperparams), so that no grid search is needed. Every key is described in
# config/schema/config.schema.yaml; config/search.yaml is the full grid, config/smoke.yaml a tiny run.

# Grid sizes g of the g×g environments (obstacle counts 20: 6+1, 30: 9+1, 40: 12+3 come with the size).
envs: [20, 30, 40]
agents: [qtable, mlp, snn, qmlp, qsnn]

# Environment constants for every size (qspirl.env.grid.EnvConfig fields); empty: the paper's values and,
# where it is silent, the authors' code's: layout paper (seeds 2000-2099 are the paper's test layouts),
# obstacle_distance after_move, goal_step_penalty false, cell_size_m 24.6/(28·√2) (PL in metres).
env: {}
# Constants for one size only, e.g. a size without default obstacle counts:
#   env_by_size: {25: {n_static: 8, n_dynamic: 2}}
env_by_size: {}

# Training hyperparameters (qspirl.training.config.TrainConfig fields); unset ones keep the paper's values and,
# where it is silent, the authors' code's: tau_schedule per_step, explore_valid_only true,
# tabular_lr 0.005, episode_seeds shared, spike_replay stored (docs/choices.md).
train:
  episodes: 800

seeds:
  # Run seeds r: they set the network's initialisation and the exploration draws; training episode k
  # uses environment seed k (train.episode_seeds: shared; per_run: seed_stride·r + k). Five (chosen;
  # the paper trains one): selection pools a config's seeds, and the tables gain the seed study.
  train: [1, 2, 3, 4, 5]
  validation: {first: 1000, count: 100}
  test: {first: 2000, count: 100}

selection:
  # Keep candidates with validation SR ≥ threshold, then the smallest path length (paper §III-C).
  threshold: 0.95
  # What competes with several training seeds: config (seeds pooled) or run (the best single run).
  unit: config
  # The seeds candidates are compared on: validation; test flatters the reported numbers (a switch).
  split: validation

evaluate:
  # Every evaluation plays both greedy protocols; this one is the headline. false: the argmax over
  # all five actions, the paper's π (§III-D) and the authors' evaluation routine; true: over the
  # valid actions only.
  mask_invalid: false

qtable:
  # Seed of the Poisson realisations a spiking network's Q-table is built from (chosen).
  encoding_seed: 0
  # Realisations averaged per state: 1, the paper's text; the authors' code averages 10.
  encoding_draws: 1

# Candidates per agent. A list value is a set of values to search (see config/search.yaml);
# `envs` restricts an entry to some sizes. These are the paper's selected values.
candidates:
  qtable:
    - {}
  mlp:
    - {activation: relu}
  qmlp:
    - {activation: relu}
  snn:
    - {envs: [20], f_max: 100, num_steps: 10, dt: 0.2, tau_mem: 0.02, tau_syn: 0.01}
    - {envs: [30], f_max: 100, num_steps: 5, dt: 0.05, tau_mem: 0.01, tau_syn: 0.005}
    - {envs: [40], f_max: 100, num_steps: 20, dt: 0.2, tau_mem: 0.04, tau_syn: 0.02}
  qsnn:
    - {envs: [20], f_max: 100, num_steps: 10, dt: 0.1, tau_mem: 0.04, tau_syn: 0.01}
    - {envs: [30], f_max: 100, num_steps: 20, dt: 0.05, tau_mem: 0.02, tau_syn: 0.005}
    - {envs: [40], f_max: 200, num_steps: 5, dt: 0.01, tau_mem: 0.01, tau_syn: 0.005}

figures:
  # The agent whose test trajectories are drawn in every environment.
  trajectory_agent: qsnn
  # Episodes in the rolling success rate of the training curves.
  rolling_window: 50

# Cluster budget of one training job per agent (mem_mb in MB, runtime in minutes).
resources:
  train:
    qtable: {mem_mb: 1000, runtime: 15}
    mlp: {mem_mb: 2000, runtime: 60}
    snn: {mem_mb: 2000, runtime: 120}
    qmlp: {mem_mb: 3000, runtime: 240}
    qsnn: {mem_mb: 3000, runtime: 480}

# Agent against agent (results/tables/agent_comparison.parquet, qspirl.evaluation.stats.compare_agents):
# resamples of the paired bootstrap (SPL; the SR interval) and the seed they are drawn from.
statistics:
  n_resamples: 10000
  seed: 0

# The reproduction report (results/paper/report.pdf): the TeX engine that compiles it. auto takes
# latexmk, else tectonic, when on PATH as the workflow is planned; none writes the LaTeX only.
report:
  engine: auto

# The reproduction ledger: one variant per flipped switch (see config/ablation.yaml); none here.
ablation:
  variants: []

# The hardware episode (workflow/rules/hardware.smk): the selected 20×20 QSNN on one test seed.
# env and agent pick the selected run that goes to the backend (a size not in envs, or an agent not
# in agents, skips the hardware outputs with a warning); the hardware path builds the QSNN's circuit
# only, so agent is qsnn.
# backend: fake_fez is the local fake ibm_fez with its noise model (simulated by Aer, no account);
# aer is noiseless (shot noise only); `none` skips the hardware rules; any other name is an IBM
# Quantum backend (e.g. ibm_fez), which needs QISKIT_IBM_TOKEN and QISKIT_IBM_INSTANCE set.
# Optional keys (defaults in qspirl.hardware.config.HardwareConfig): max_steps (cap on the episode),
# optimization_level (1) and seed_transpiler (1), which put the 8 logical qubits on 8 physical
# ones of ibm_fez, or initial_layout (a list of physical qubits); for IBM backends channel
# (ibm_quantum_platform), session (true: the steps run in one Session) and resilience_level (0).
# noisy_eval (null: on for fake_fez and aer, off for IBM backends) adds the noisy Q-table over every
# test seed: each state's circuit run once through the backend (and once with shot noise alone) in one
# batched job, the measured Q-values frozen into a table and played like the exact one
# (results/tables/noisy_eval.parquet, results/paper/noisy_eval.tex).
hardware:
  env: 20
  agent: qsnn
  backend: fake_fez
  shots: 1024
  seed: 2000
