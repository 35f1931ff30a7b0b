$schema: "https://json-schema.org/draft/2020-12/schema"
title: qspirl pipeline configuration
description: >
  Validated by the Snakefile at start-up (snakemake.utils.validate) and by
  qspirl.config.load_config outside Snakemake. Cross-field rules (seed sets disjoint, every size
  buildable, hyperparameters known to the library) live in qspirl.config.validate_config.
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
        type: integer
        minimum: 0
      count:
        $ref: "#/$defs/count"
  env_overrides:
    description: constants of qspirl.env.EnvConfig (the size comes from envs)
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
        type: integer
        minimum: 0
      n_dynamic:
        type: integer
        minimum: 0
      start:
        $ref: "#/$defs/cell"
      goal:
        $ref: "#/$defs/cell"
      max_steps:
        $ref: "#/$defs/count"
      sensor_radius:
        type: number
        minimum: 0
      diagonal_prob:
        type: number
        minimum: 0
        maximum: 1
      dynamic_period:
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
    additionalProperties:
      type: number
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
      hyperparameters of qspirl.models (f_max, num_steps, dt, tau_mem, tau_syn, activation, ...);
      a list value searches every value; 'envs' restricts the entry to some sizes
    type: object
    properties:
      envs:
        type: array
        minItems: 1
        items:
          $ref: "#/$defs/size"
    additionalProperties:
      $ref: "#/$defs/hparam_value"
  candidate_list:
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
        description: memory of one training job, MB
        type: integer
        minimum: 1
      runtime:
        description: wall time of one training job, minutes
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
    type: array
    minItems: 1
    uniqueItems: true
    items:
      $ref: "#/$defs/agent"
  env:
    description: environment constants for every size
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
    description: fields of qspirl.train.TrainConfig (its defaults are the paper's, README "Deviations and choices" where it is silent)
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
    properties:
      episodes:
        $ref: "#/$defs/count"
      buffer_size:
        $ref: "#/$defs/count"
      batch_size:
        $ref: "#/$defs/count"
      target_sync:
        $ref: "#/$defs/count"
      checkpoint_every:
        $ref: "#/$defs/count"
      seed_stride:
        $ref: "#/$defs/count"
      learning_starts:
        type: integer
        minimum: 0
      gamma:
        type: number
        minimum: 0
        maximum: 1
      epsilon:
        type: number
        minimum: 0
        maximum: 1
      bootstrap_on_timeout:
        type: boolean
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
    additionalProperties:
      type: number
      minimum: 0
  seeds:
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
        $ref: "#/$defs/seed_set"
      test:
        $ref: "#/$defs/seed_set"
  selection:
    type: object
    propertyNames:
      enum: [threshold, unit]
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
    default: {}
  evaluate:
    type: object
    propertyNames:
      enum: [mask_invalid]
    properties:
      mask_invalid:
        description: greedy over the valid actions only in validation, test and hardware episodes (the authors' evaluation)
        type: boolean
        default: true
    default: {}
  qtable:
    type: object
    propertyNames:
      enum: [encoding_seed]
    properties:
      encoding_seed:
        description: seed of the one Poisson realisation a spiking network's Q-table is built from
        type: integer
        minimum: 0
        default: 0
    default: {}
  candidates:
    description: per agent, the candidate hyperparameters (a grid) to train and select from
    type: object
    propertyNames:
      $ref: "#/$defs/agent"
    additionalProperties:
      $ref: "#/$defs/candidate_list"
  figures:
    type: object
    propertyNames:
      enum: [trajectory_agent, rolling_window]
    properties:
      trajectory_agent:
        $ref: "#/$defs/agent"
        default: qsnn
      rolling_window:
        description: episodes in the rolling success rate of the training curves
        $ref: "#/$defs/count"
        default: 50
    default: {}
  resources:
    type: object
    propertyNames:
      enum: [train]
    required: [train]
    properties:
      train:
        description: per agent, mem_mb and runtime (minutes) of one training job
        type: object
        propertyNames:
          $ref: "#/$defs/agent"
        additionalProperties:
          $ref: "#/$defs/budget"
  statistics:
    description: the agent comparison (qspirl.stats.compare_agents)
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
    description: the reproduction report results/paper/report.pdf (qspirl.document)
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
      retrains the configured agents on every training seed; empty - no ledger
    type: object
    propertyNames:
      enum: [variants]
    properties:
      variants:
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
              pattern: "^(env|train|hparams|evaluate|selection)[.][a-z_]+$"
            value:
              type: [number, string, boolean]
            agents:
              description: the agents this switch applies to (default - every configured agent)
              type: array
              minItems: 1
              items:
                $ref: "#/$defs/agent"
        default: []
    default: {}
  hardware:
    description: >
      the hardware episode (workflow/rules/hardware.smk; fields of qspirl.hardware.HardwareConfig,
      which checks them further); backend none skips it
    type: object
    propertyNames:
      enum: [backend, shots, seed, max_steps, optimization_level, seed_transpiler, initial_layout, channel,
             session, resilience_level, noisy_eval]
    properties:
      backend:
        description: "fake_fez (local fake ibm_fez with its noise model), aer (noiseless), an IBM backend, or none"
        type: string
        pattern: "^[A-Za-z0-9_]+$"
        default: none
      shots:
        $ref: "#/$defs/count"
        default: 1024
      seed:
        description: the test seed of the hardware episode
        type: integer
        minimum: 0
        default: 2000
      max_steps:
        description: cap on the episode's steps (null - the environment's max_steps)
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
        description: physical qubit of each logical qubit, pinning the layout (default null - the transpiler's)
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
        description: Estimator resilience level on an IBM backend (default 0 - raw estimates, as simulated)
        type: integer
        minimum: 0
        maximum: 2
      noisy_eval:
        description: >
          also evaluate the Q-table realised on the backend over every test seed (rule noisy_eval: the
          2560 circuits in batched jobs per condition, shot noise alone and the backend); null (the
          default) - on for fake_fez and aer, off for an IBM backend, where it would spend ~15 min of QPU time
        oneOf:
          - type: boolean
          - type: "null"
    default: {}
