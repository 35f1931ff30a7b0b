# The dense part of the paper's search, as an overlay on config/search.yaml: the Q-table and the
# three activations of each of MLP and QMLP in every size, one training seed each: 21 trainings
# through selection, the Q-table, the test episodes and results/tables/ranking.parquet (where the
# paper's selected activation ranks on validation).
#   snakemake --cores 2 --configfile config/search.yaml config/search_dense.yaml
# It writes the same results/ as the default: run it in its own checkout to keep both. It trains no
# QSNN, so it has no hardware run, and the trajectory figure draws the MLP.

agents: [qtable, mlp, qmlp]
figures:
  trajectory_agent: mlp
hardware:
  backend: none
