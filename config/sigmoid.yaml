# MLP and QMLP with the sigmoid activation, which won the search's dense part on one seed in five of
# its six networks (config/search_dense.yaml, docs/selection.md), trained with the default's five
# seeds in every size: their seed means stand beside those of the paper's ReLU in the default's main
# table, to tell a better activation from a lucky draw.
#   snakemake --cores 2 --configfile config/sigmoid.yaml
# It writes the same results/ as the default: run it in its own checkout to keep both.

agents: [mlp, qmlp]
candidates:
  mlp:
    - {activation: sigmoid}
  qmlp:
    - {activation: sigmoid}
figures:
  trajectory_agent: mlp
hardware:
  backend: none
