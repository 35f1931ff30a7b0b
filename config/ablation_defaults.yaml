# The ledger of the choices whose default follows the paper's text or the authors' code where they
# disagree (docs/choices.md): the spiking neuron's gradient, initialisation and readout, the Q-table's
# encoding draws, the greedy protocol, exploration over all five actions and the selection split, on
# the 20×20 Q-table and SNN with three training seeds (6 default runs, 4 of them beyond the default
# pipeline's, and 15 variant runs: 31 minutes on two cores beside a test run). An overlay on the
# default config; build only the ledger:
#   snakemake --cores 2 results/tables/ledger.parquet results/paper/ledger.tex --configfile config/ablation_defaults.yaml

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
    - {switch: train.explore_valid_only, value: false}
    - {switch: hparams.norse_reset, value: detached, agents: [snn]}
    - {switch: hparams.init, value: firing, agents: [snn]}
    - {switch: hparams.readout, value: max, agents: [snn]}
    - {switch: qtable.encoding_draws, value: 10, agents: [snn]}
    - {switch: evaluate.mask_invalid, value: true}
    - {switch: selection.unit, value: run}
    - {switch: selection.split, value: test}
