$schema: "https://json-schema.org/draft/2020-12/schema"
title: qspirl pipeline configuration
description: >
  Validated by the Snakefile at start-up (snakemake.utils.validate) and by
  qspirl.pipeline.validation.load_config outside Snakemake. This schema holds every type, range, enum and known
  key; cross-field rules (seed sets disjoint, every size buildable, hyperparameters known to the
  library) live in qspirl.pipeline.validation.validate_config. config/README.md lists every key, generated from
  this file by python -m qspirl.pipeline.configdoc.
type: object
propertyNames:
  enum: [envs, agents, env, env_by_size, train, seeds, selection, evaluate, qtable, candidates, figures, resources,
         hardware, statistics, report, ablation]
required: [envs, agents, train, seeds, candidates, resources]

$defs:
  agent:
    enum: [qtable, mlp, snn, qmlp, qsnn]
  size:
    type: integer
    minimum: 4
  count:
    type: integer
    minimum: 1
  seed_set:
    description: "seeds first, first + 1, ..., first + count - 1"
    type: object
    propertyNames:
      enum: [first, count]
    required: [first, count]
    properties:
      first:
        description: the first environment seed of the set
        type: integer
        minimum: 0
      count:
        description: how many consecutive seeds the set has (one episode each)
        $ref: "#/$defs/count"
  env_overrides:
    description: constants of qspirl.env.grid.EnvConfig (the size comes from envs; docs/environment.md, docs/reward.md)
    type: object
    propertyNames:
      enum:
        - n_static
        - n_dynamic
        - start
        - goal
        - max_steps
        - sensor_radius
        - diagonal_prob
        - beta1
        - beta2
        - beta3
        - step_penalty
        - goal_reward
        - collision_reward
        - timeout_penalty
        - dynamic_period
        - layout
        - obstacle_distance
        - goal_step_penalty
        - cell_size_m
    properties:
      n_static:
        description: "randomized static obstacles (paper section III-A; sizes 20, 30, 40: 6, 9, 12); the training-only diagonal obstacle comes on top"
        type: integer
        minimum: 0
      n_dynamic:
        description: "dynamic obstacles (paper section III-A; sizes 20, 30, 40: 1, 1, 3)"
        type: integer
        minimum: 0
      start:
        description: "start cell [x, y] (the paper: a fixed cell)"
        $ref: "#/$defs/cell"
      goal:
        description: "goal cell [x, y] (the paper: a fixed cell); by default the corner [g-1, g-1]"
        $ref: "#/$defs/cell"
      max_steps:
        description: "T_max, the step limit of an episode (paper section III-A: 300); the last step is a timeout"
        $ref: "#/$defs/count"
      sensor_radius:
        description: "D_o reports the nearest obstacle's motion only if it is dynamic and at most this far, in cells (the paper: \"nearby\")"
        type: number
        minimum: 0
      diagonal_prob:
        description: probability that a training episode places the diagonal obstacle at start + (n, n), n uniform in 1..g-3
        type: number
        minimum: 0
        maximum: 1
      beta1:
        description: "reward coefficient of the goal-distance progress d_{t-1} - d_t"
        type: number
      beta2:
        description: "reward coefficient in exp(beta2 (d°_{t-1} - d°_t)), the obstacle term (the paper: beta2 < 0)"
        type: number
      beta3:
        description: reward coefficient of sin(alpha_t), the angle between goal and obstacle directions
        type: number
      step_penalty:
        description: "subtracted from every step's reward (the paper: \"a small per-step penalty\")"
        type: number
      goal_reward:
        description: added to the reward of the step that reaches the goal
        type: number
      collision_reward:
        description: the reward of a step that hits an obstacle or leaves the grid, instead of the shaped reward
        type: number
      timeout_penalty:
        description: added to the reward of the step that reaches max_steps
        type: number
      dynamic_period:
        description: "dynamic obstacles move one cell every this many agent steps (the paper: every 2)"
        $ref: "#/$defs/count"
      layout:
        description: "layout sampler: paper (the authors' procedure; seeds 2000-2099 are the paper's test layouts) or uniform"
        enum: [paper, uniform]
      obstacle_distance:
        description: >
          d°_{t-1} of the reward's obstacle term: from the previous cell to the obstacles after this step's
          move (after_move, the authors' code) or as observed before it (before_move)
        enum: [after_move, before_move]
      goal_step_penalty:
        description: whether the step that reaches the goal also pays the step penalty (false, the authors' code)
        type: boolean
      cell_size_m:
        description: length of one cell in metres; path lengths (PL) are reported in metres (default 24.6/(28*sqrt 2))
        type: number
        exclusiveMinimum: 0
  cell:
    type: array
    items:
      type: integer
      minimum: 0
    minItems: 2
    maxItems: 2
  hparam_value:
    description: one value, or the list of values to search
    oneOf:
      - type: [number, string, boolean]
      - type: array
        minItems: 1
        items:
          type: [number, string, boolean]
  candidate:
    description: >
      hyperparameters of qspirl.agents.networks (the fields of its dataclass for the agent; the library checks
      them); a list value searches every value; 'envs' restricts the entry to some sizes
    type: object
    properties:
      envs:
        description: "the grid sizes this entry applies to (default: every size in envs)"
        type: array
        minItems: 1
        items:
          $ref: "#/$defs/size"
      activation:
        description: "mlp, qmlp: the hidden layers' activation: relu, tanh or sigmoid (the paper's grid)"
        $ref: "#/$defs/hparam_value"
      hidden:
        description: "hidden width (paper Table fixed_hyperparams: 30 classical, 35 quantum)"
        $ref: "#/$defs/hparam_value"
      f_max:
        description: "snn, qsnn: the Poisson encoder's rate f_max in Hz: p = 1 - exp(-f_max x dt) (grid 20, 100, 200)"
        $ref: "#/$defs/hparam_value"
      num_steps:
        description: "snn, qsnn: T, the time steps of one forward pass (grid 5, 10, 15, 20, 30)"
        $ref: "#/$defs/hparam_value"
      dt:
        description: "snn, qsnn: the encoder's step Δt in seconds (grid 0.01, 0.05, 0.1, 0.2)"
        $ref: "#/$defs/hparam_value"
      tau_mem:
        description: "snn, qsnn: membrane time constant τ_mem in seconds (grid 0.01, 0.02, 0.04)"
        $ref: "#/$defs/hparam_value"
      tau_syn:
        description: "snn, qsnn: synaptic time constant τ_syn in seconds (grid 0.005, 0.01, 0.02)"
        $ref: "#/$defs/hparam_value"
      neuron:
        description: >
          snn, qsnn: the LIF model: norse (the authors' Norse LIFCell, an Euler step of 1 ms whatever
          dt) or exact (snnTorch Synaptic with decays exp(-dt/τ))
        $ref: "#/$defs/hparam_value"
      norse_reset:
        description: >
          snn, qsnn with neuron norse: graph (default: the surrogate gradient flows through the
          reset v = (1 - z) v, as Norse's LIFCell computes it, the authors') or detached (no gradient
          through the reset)
        $ref: "#/$defs/hparam_value"
      init:
        description: >
          snn, qsnn: the spiking layers' initialisation: torch (default: PyTorch's, the authors'; some
          configs start with a silent layer) or firing (rescaled so every layer fires at init)
        $ref: "#/$defs/hparam_value"
      readout:
        description: >
          snn, qsnn: what the readout gets of the last spiking layer's spikes: mean (default: the
          rate over T, the paper's text) or max (the maximum over T, the authors' code)
        $ref: "#/$defs/hparam_value"
      scaling_init:
        description: >
          qmlp, qsnn: the circuit's initial input scaling: uniform (default: U[0, 2π) like the
          weights, PennyLane TorchLayer's draw, the authors') or ones (scaling = 1)
        $ref: "#/$defs/hparam_value"
      quantum_backend:
        description: "qmlp, qsnn: the circuit's simulator: torch (batched, trains) or pennylane (the reference)"
        $ref: "#/$defs/hparam_value"
      n_qubits:
        description: "qmlp, qsnn: qubits q of the circuit (the paper: 8)"
        $ref: "#/$defs/hparam_value"
      n_layers:
        description: "qmlp, qsnn: variational layers L of the circuit (the paper: 3)"
        $ref: "#/$defs/hparam_value"
    additionalProperties:
      $ref: "#/$defs/hparam_value"
  candidate_list:
    description: the agent's candidate entries; each stands for the grid of its list values
    type: array
    minItems: 1
    items:
      $ref: "#/$defs/candidate"
  budget:
    type: object
    propertyNames:
      enum: [mem_mb, runtime]
    required: [mem_mb, runtime]
    properties:
      mem_mb:
        description: memory of one training run, MB (a bundle of K asks for more, docs/pipeline.md)
        type: integer
        minimum: 1
      runtime:
        description: wall time of one training run, minutes (a bundle of K asks for K times it)
        type: integer
        minimum: 1

properties:
  envs:
    description: grid sizes g of the g x g environments
    type: array
    minItems: 1
    uniqueItems: true
    items:
      $ref: "#/$defs/size"
  agents:
    description: the agents to train, evaluate and report (paper section III-B)
    type: array
    minItems: 1
    uniqueItems: true
    items:
      $ref: "#/$defs/agent"
  env:
    description: environment constants for every size (fields of qspirl.env.grid.EnvConfig; docs/environment.md, docs/reward.md)
    $ref: "#/$defs/env_overrides"
    default: {}
  env_by_size:
    description: "environment constants for one size, e.g. {25: {n_static: 8, n_dynamic: 2}}"
    type: object
    propertyNames:
      pattern: "^[0-9]+$"
    additionalProperties:
      $ref: "#/$defs/env_overrides"
    default: {}
  train:
    description: "fields of qspirl.training.config.TrainConfig: the paper's values and, where it is silent, the authors' code's (docs/training.md); bundle, how many runs one job trains"
    type: object
    propertyNames:
      enum:
        - episodes
        - gamma
        - buffer_size
        - batch_size
        - target_sync
        - lr
        - grad_clip
        - learning_starts
        - tau0
        - tau_decay
        - tau_min
        - tau_schedule
        - explore_valid_only
        - epsilon
        - tabular_lr
        - episode_seeds
        - seed_stride
        - spike_replay
        - bootstrap_on_timeout
        - checkpoint_every
        - device
        - bundle
        - twins
    properties:
      episodes:
        description: "training episodes of one run (the paper: 800)"
        $ref: "#/$defs/count"
      gamma:
        description: "discount factor γ of the TD target (the paper: 0.9)"
        type: number
        minimum: 0
        maximum: 1
      buffer_size:
        description: "replay buffer capacity in transitions (the paper: 10^5)"
        $ref: "#/$defs/count"
      batch_size:
        description: "transitions per gradient step (the paper: 128)"
        $ref: "#/$defs/count"
      target_sync:
        description: "environment steps between copies of the online network into the target network (the paper: 500)"
        $ref: "#/$defs/count"
      lr:
        description: "Adam's learning rate (the paper: 0.005)"
        type: number
        minimum: 0
      grad_clip:
        description: "gradient-norm clip of every update (the paper: 1.0)"
        type: number
        minimum: 0
      learning_starts:
        description: "environment steps before the first gradient step (the paper: 1000)"
        type: integer
        minimum: 0
      tau0:
        description: "initial Boltzmann temperature T_0; τ_t = max(tau_min, tau0 tau_decay^t) (the paper: 1.0)"
        type: number
        exclusiveMinimum: 0
      tau_decay:
        description: "temperature decay factor λ_T per step or episode, as tau_schedule says (the paper: 0.999)"
        type: number
        minimum: 0
      tau_min:
        description: "temperature floor T_min (the paper: 0.05)"
        type: number
        exclusiveMinimum: 0
      epsilon:
        description: "probability of a uniformly random valid action instead of the Boltzmann draw (the paper: 0.01)"
        type: number
        minimum: 0
        maximum: 1
      tabular_lr:
        description: TD(0) step size of the Q-table agent (default 0.005, the paper's learning rate, as the authors' tabular update uses it)
        type: number
        minimum: 0
      seed_stride:
        description: "with episode_seeds per_run, episode k of run r uses environment seed seed_stride r + k"
        $ref: "#/$defs/count"
      bootstrap_on_timeout:
        description: "whether the TD target of the step that reaches max_steps bootstraps from the next state (false: a timeout is terminal)"
        type: boolean
      checkpoint_every:
        description: episodes between checkpoints of a training run (a killed run resumes from the last one)
        $ref: "#/$defs/count"
      tau_schedule:
        description: "Boltzmann temperature decayed per environment step (per_step, the authors' code) or per episode"
        enum: [per_step, per_episode]
      explore_valid_only:
        description: Boltzmann sampling over the valid actions only (true, the authors' code) or over all five
        type: boolean
      episode_seeds:
        description: "environment seed of training episode k: k for every run (shared, the authors' code) or seed_stride*r + k (per_run)"
        enum: [shared, per_run]
      spike_replay:
        description: "spiking agents replay each visited state's one stored spike train (stored, the authors' code) or draw afresh (fresh)"
        enum: [stored, fresh]
      device:
        description: "where a training job's networks run: cpu, cuda, or auto (cuda when the job sees a GPU)"
        enum: [cpu, cuda, auto]
      twins:
        description: >-
          a run that another run of its env × agent trains to the bit (the same seed; with neuron norse
          f_max and dt count only as their product, all products from 18 on as one): copy (train the first, give the other its files,
          Q-table and validation with its own hyperparameters) or train (train, convert and validate each); a workflow setting, not part of a run
          (docs/pipeline.md)
        enum: [copy, train]
        default: copy
      bundle:
        description: >-
          runs per training job (a workflow setting, not part of a run: its files do not depend on it):
          one number for every agent, or agent: number (agents not named keep their default); 1 is one
          job per run (docs/pipeline.md)
        oneOf:
          - $ref: "#/$defs/count"
          - type: object
            propertyNames:
              $ref: "#/$defs/agent"
            additionalProperties:
              $ref: "#/$defs/count"
  seeds:
    description: "the run seeds and the environment seeds of validation and test (paper section III-E: test 2000..2099)"
    type: object
    propertyNames:
      enum: [train, validation, test]
    required: [train, validation, test]
    properties:
      train:
        description: run seeds r (network initialisation and exploration draws; train.episode_seeds sets the layouts)
        type: array
        minItems: 1
        uniqueItems: true
        items:
          type: integer
          minimum: 0
      validation:
        description: the layouts candidates are selected on (paper section III-C)
        $ref: "#/$defs/seed_set"
      test:
        description: the held-out layouts of the reported metrics (paper section III-E)
        $ref: "#/$defs/seed_set"
  selection:
    description: how the reported candidate of each env and agent is chosen (paper section III-C)
    type: object
    propertyNames:
      enum: [threshold, unit, split]
    properties:
      threshold:
        description: keep candidates with validation success rate >= threshold (paper section III-C)
        type: number
        minimum: 0
        maximum: 1
        default: 0.95
      unit:
        description: >
          what competes: config (a config's validation episodes pooled over its training seeds) or run
          (every training run on its own, the best single run reported, as the paper's one-run search)
        enum: [config, run]
        default: config
      split:
        description: >
          the seeds selection compares candidates on: validation (the reserved validation layouts) or test
          (the test layouts the results are reported on, which flatters them; the paper names no validation set)
        enum: [validation, test]
        default: validation
    default: {}
  evaluate:
    description: >
      the greedy episodes of validation, test, hardware and the noisy evaluation (paper section III-E); every
      evaluation plays both protocols, unmasked and masked
    type: object
    propertyNames:
      enum: [mask_invalid]
    properties:
      mask_invalid:
        description: >
          the headline protocol, which selection, the main metrics and the hardware episode use: false, the
          argmax over all five actions (the paper's policy, and the authors' evaluation routine); true, over the
          valid actions only
        type: boolean
        default: false
    default: {}
  qtable:
    description: the Q-table conversion (paper section III-D)
    type: object
    propertyNames:
      enum: [encoding_seed, encoding_draws]
    properties:
      encoding_seed:
        description: seed of the generator that draws a spiking network's Poisson realisations for its Q-table
        type: integer
        minimum: 0
        default: 0
      encoding_draws:
        description: >
          Poisson realisations a spiking network's Q-values are averaged over per state: 1 (the paper's text)
          or more (the authors' code averages 10); needs hardware.backend none when above 1
        type: integer
        minimum: 1
        default: 1
    default: {}
  candidates:
    description: per agent, the candidate hyperparameters (a grid) to train and select from
    type: object
    propertyNames:
      $ref: "#/$defs/agent"
    additionalProperties:
      $ref: "#/$defs/candidate_list"
  figures:
    description: the trajectory figure and the training curves
    type: object
    propertyNames:
      enum: [trajectory_agent, rolling_window]
    properties:
      trajectory_agent:
        description: the agent whose test trajectories the trajectory figure draws (a configured agent)
        $ref: "#/$defs/agent"
        default: qsnn
      rolling_window:
        description: episodes in the rolling success rate of the training curves
        $ref: "#/$defs/count"
        default: 50
    default: {}
  resources:
    description: cluster budgets of the jobs (the other rules' budgets are in profiles/)
    type: object
    propertyNames:
      enum: [train]
    required: [train]
    properties:
      train:
        description: per agent, mem_mb and runtime (minutes) of one training run
        type: object
        propertyNames:
          $ref: "#/$defs/agent"
        additionalProperties:
          $ref: "#/$defs/budget"
  statistics:
    description: the agent comparison (qspirl.evaluation.stats.compare_agents)
    type: object
    propertyNames:
      enum: [n_resamples, seed]
    properties:
      n_resamples:
        description: resamples of the paired bootstrap over (training seed, test seed) pairs
        $ref: "#/$defs/count"
        default: 10000
      seed:
        description: seed of the bootstrap's resampling (each table row draws from it, its env and pair)
        type: integer
        minimum: 0
        default: 0
    default: {}
  report:
    description: the reproduction report results/paper/report.pdf (qspirl.report.latex_document)
    type: object
    propertyNames:
      enum: [engine]
    properties:
      engine:
        description: >
          TeX engine that compiles it: auto (latexmk, else tectonic, if on PATH when the workflow is
          planned), latexmk, tectonic, or none (write the LaTeX source and say how to compile it)
        enum: [auto, latexmk, tectonic, none]
        default: auto
    default: {}
  ablation:
    description: >
      the reproduction ledger (config/ablation.yaml): each variant flips one switch from the default and
      retrains the configured agents on every training seed; empty: no ledger
    type: object
    propertyNames:
      enum: [variants]
    properties:
      variants:
        description: the variants, one switch value each
        type: array
        items:
          type: object
          propertyNames:
            enum: [switch, value, agents]
          required: [switch, value]
          properties:
            switch:
              description: "a dotted key: env.<field>, train.<field>, hparams.<field>, evaluate.<field> or selection.<field>"
              type: string
              pattern: "^(env|train|hparams|qtable|evaluate|selection)[.][a-z_]+$"
            value:
              description: the value the switch takes in this variant (not its default)
              type: [number, string, boolean]
            agents:
              description: "the agents this switch applies to (default: every configured agent)"
              type: array
              minItems: 1
              items:
                $ref: "#/$defs/agent"
        default: []
    default: {}
  hardware:
    description: >
      the hardware episode (workflow/rules/hardware.smk): env and agent pick the selected run it plays, the
      other keys are fields of qspirl.hardware.config.HardwareConfig, which checks them further; backend none
      skips it
    type: object
    propertyNames:
      enum: [env, agent, backend, shots, seed, max_steps, optimization_level, seed_transpiler, initial_layout,
             channel, session, resilience_level, noisy_eval, noisy_eval_states]
    properties:
      env:
        description: >
          the grid size whose selected run plays the hardware episode and the noisy evaluation (paper section
          IV-D: 20); a size not in envs skips the hardware outputs, with a warning
        $ref: "#/$defs/size"
        default: 20
      agent:
        description: >
          the agent whose selected run goes to the backend: only the QSNN, whose VQC is the circuit the
          hardware path builds and checks (qspirl.hardware.exact.check_qsnn); an agent not in agents skips
          the hardware outputs, with a warning
        enum: [qsnn]
        default: qsnn
      backend:
        description: "fake_fez (local fake ibm_fez with its noise model), aer (noiseless), an IBM backend, or none"
        type: string
        pattern: "^[A-Za-z0-9_]+$"
        default: none
      shots:
        description: "shots per circuit evaluation (paper section IV-D: 1024)"
        $ref: "#/$defs/count"
        default: 1024
      seed:
        description: the test seed of the hardware episode
        type: integer
        minimum: 0
        default: 2000
      max_steps:
        description: "cap on the episode's steps (null: the environment's max_steps)"
        oneOf:
          - $ref: "#/$defs/count"
          - type: "null"
        default: null
      optimization_level:
        description: >
          preset pass manager level (default 1: with seed_transpiler 1 the VQC's 8 logical qubits land
          on 8 physical qubits of FakeFez; levels 2 and 3 route through 12, and a simulated step then
          takes ~20 s instead of ~1 s)
        enum: [0, 1, 2, 3]
      seed_transpiler:
        description: seed of the transpiler's layout and routing search (default 1)
        type: integer
        minimum: 0
      initial_layout:
        description: "physical qubit of each logical qubit, pinning the layout (default null: the transpiler's)"
        oneOf:
          - type: array
            uniqueItems: true
            items:
              type: integer
              minimum: 0
          - type: "null"
      channel:
        description: QiskitRuntimeService channel of an IBM backend (default ibm_quantum_platform)
        enum: [ibm_quantum_platform, ibm_cloud]
      session:
        description: run an IBM backend's steps in one Session (default true; false submits plain jobs)
        type: boolean
      resilience_level:
        description: "Estimator resilience level on an IBM backend (default 0: raw estimates, as simulated)"
        type: integer
        minimum: 0
        maximum: 2
      noisy_eval:
        description: >
          also evaluate the Q-table realised on the backend over every test seed (rule noisy_eval: the
          2560 circuits in batched jobs per condition, shot noise alone and the backend); null (the
          default): on for fake_fez and aer, off for an IBM backend, where it would spend ~15 min of QPU time
        oneOf:
          - type: boolean
          - type: "null"
      noisy_eval_states:
        description: >
          how many states' circuits the noisy evaluation runs (default null: all 2560); N: a uniform
          sample of N states drawn from hardware.seed, the other rows keeping the exact Q-table's values:
          the changed-action share estimated in fewer jobs, while SR and SPL then play a partly noisy
          table (the smoke config samples 64)
        oneOf:
          - type: integer
            minimum: 1
            maximum: 2560
          - type: "null"
    default: {}
