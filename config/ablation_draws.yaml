# The Q-table's encoding draws where spikes are least certain: the ledger's qtable.encoding_draws
# row for the SNN and QSNN at 30×30 and 40×40 over the default's five training seeds (the 40×40
# QSNN's f_max·Δt = 2 gives a spike probability of 0.865 per step; every other selected config's is
# at least 0.993). It retrains nothing after `make paper`: the default runs' models are converted
# again with ten draws and played on the test seeds. An overlay on the default config; build only
# the ledger (in the checkout that ran `make paper`):
#   snakemake --cores 2 results/tables/ledger.parquet results/paper/ledger.tex --configfile config/ablation_draws.yaml

envs: [30, 40]
agents: [snn, qsnn]
hardware:
  backend: none

ablation:
  variants:
    - {switch: qtable.encoding_draws, value: 10}
