# The reproduction ledger (issue "the paper's own experiment by default"): every choice where the paper
# is silent, flipped alone from the default, on 20×20 with three training seeds, as an overlay on the
# default config:
#   snakemake --cores 2 --configfile config/ablation.yaml
# The default runs are the main pipeline's (results/runs/20/...); each training variant retrains the
# first candidate of every agent it names (results/ablation/<variant>/...). Output:
# results/tables/ledger.parquet and results/paper/ledger.tex (also in the report).
# 9 default + 90 variant trainings (about 3 core-hours here).

envs: [20]
agents: [qtable, snn, qsnn]
seeds:
  train: [1, 2, 3]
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
    - {switch: train.spike_replay, value: fresh, agents: [snn, qsnn]}
    - {switch: hparams.neuron, value: exact, agents: [snn, qsnn]}
    - {switch: hparams.norse_reset, value: detached, agents: [snn, qsnn]}
    - {switch: hparams.init, value: firing, agents: [snn, qsnn]}
    - {switch: hparams.readout, value: max, agents: [snn, qsnn]}
    - {switch: hparams.scaling_init, value: ones, agents: [qsnn]}
    - {switch: qtable.encoding_draws, value: 10, agents: [snn, qsnn]}
    - {switch: evaluate.mask_invalid, value: true}
    - {switch: selection.unit, value: run}
    - {switch: selection.split, value: test}
