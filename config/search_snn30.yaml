# One slice of the paper's search, as an overlay on config/search.yaml: the 30×30 SNN's 540
# configurations, one training seed each, through selection, the Q-table, the test episodes and
# results/tables/ranking.parquet (where the paper's selected configuration ranks on validation).
#   snakemake --cores 2 --configfile config/search.yaml config/search_snn30.yaml
# It writes the same results/ as the default: run it in its own checkout to keep both. It trains no
# QSNN, so it has no hardware run, and the trajectory figure draws the SNN.

envs: [30]
agents: [snn]
figures:
  trajectory_agent: snn
hardware:
  backend: none
