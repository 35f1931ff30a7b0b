# The winner of the 30×30 SNN search slice (config/search_snn30.yaml: one training seed per
# configuration, docs/search_snn30.md), trained with the default's five seeds, to tell a better
# configuration from a lucky draw: its seed mean stands beside that of the paper's configuration in
# the default's main table.
#   snakemake --cores 2 --configfile config/winners30.yaml
# Seed 1 is the slice's run, to the bit. It writes the same results/ as the default: run it in its
# own checkout to keep both.

envs: [30]
agents: [snn]
candidates:
  snn:
    - {f_max: 100, num_steps: 20, dt: 0.1, tau_mem: 0.04, tau_syn: 0.02}
figures:
  trajectory_agent: snn
hardware:
  backend: none
