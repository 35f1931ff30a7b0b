# Five training seeds per configuration, as an overlay on the default config (which trains one):
#   snakemake --cores 2 --configfile config/seeds.yaml
# Selection then compares configs on their validation episodes pooled over the seeds, every seed
# of the winner is evaluated on the test seeds, and the tables gain the mean over seeds with its
# 95% t-interval (results/tables/seed_summary.parquet, the main table's *_seed_* columns) beside
# the per-episode SE of the reported run (the first seed). 5 × 15 = 75 training jobs.

seeds:
  train: [1, 2, 3, 4, 5]
