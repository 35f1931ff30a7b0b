# The winners of the two 20×20 search slices (config/search_snn20.yaml, config/search_qsnn20.yaml:
# one training seed per configuration, docs/search_snn20.md and docs/search_qsnn20.md), trained with
# the default's five seeds, to tell a better configuration from a lucky draw: their seed means stand
# beside those of the paper's configurations in the default's main table.
#   snakemake --cores 2 --configfile config/winners20.yaml
# Seed 1 of each is its slice's run, to the bit. It writes the same results/ as the default: run it in
# its own checkout to keep both.

envs: [20]
agents: [snn, qsnn]
candidates:
  snn:
    - {f_max: 100, num_steps: 30, dt: 0.05, tau_mem: 0.01, tau_syn: 0.02}
  qsnn:
    - {f_max: 20, num_steps: 5, dt: 0.2, tau_mem: 0.02, tau_syn: 0.01}
hardware:
  backend: none
