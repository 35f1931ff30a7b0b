# The reproduction ledger without the QSNN, for a laptop: config/ablation.yaml's switches on the 20×20
# Q-table and SNN with three training seeds (6 default + 54 variant trainings, about 45 minutes on two
# cores; the full ledger with the QSNN takes about 2 hours more). An overlay on the default config;
# build only the ledger (the main tables stay the default run's):
#   snakemake --cores 2 results/tables/ledger.parquet results/paper/ledger.tex --configfile config/ablation_quick.yaml

envs: [20]
agents: [qtable, snn]
seeds:
  train: [1, 2, 3]
figures:
  trajectory_agent: snn
hardware:
  backend: none

ablation:
  variants:
    - {switch: env.layout, value: uniform}
    - {switch: env.obstacle_distance, value: before_move}
    - {switch: env.goal_step_penalty, value: true}
    - {switch: train.episode_seeds, value: per_run}
    - {switch: train.tau_schedule, value: per_episode}
    - {switch: train.explore_valid_only, value: false}
    - {switch: train.tabular_lr, value: 0.1, agents: [qtable]}
    - {switch: train.spike_replay, value: fresh, agents: [snn]}
    - {switch: hparams.neuron, value: exact, agents: [snn]}
    - {switch: hparams.norse_reset, value: detached, agents: [snn]}
    - {switch: hparams.init, value: firing, agents: [snn]}
    - {switch: hparams.readout, value: max, agents: [snn]}
    - {switch: qtable.encoding_draws, value: 10, agents: [snn]}
    - {switch: evaluate.mask_invalid, value: true}
    - {switch: selection.unit, value: run}
    - {switch: selection.split, value: test}
