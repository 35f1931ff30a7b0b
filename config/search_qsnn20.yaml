# One slice of the paper's search, as an overlay on config/search.yaml: the 20×20 QSNN's 540
# configurations, one training seed each, through selection, the Q-table, the test episodes, the
# noisy-simulator run of the winner (hardware.backend from config/search.yaml) and
# results/tables/ranking.parquet (where the paper's selected configuration ranks on validation).
#   snakemake --cores 2 --configfile config/search.yaml config/search_qsnn20.yaml
# It writes the same results/ as the default: run it in its own checkout to keep both.

envs: [20]
agents: [qsnn]
