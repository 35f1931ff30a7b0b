# The default's seed study (five training seeds) with run-level selection, as an overlay:
#   snakemake --cores 2 --configfile config/seeds_run.yaml
# Every training run competes alone on the validation seeds and the best single run is reported
# (as the paper's search, one run per configuration, would pick among seeds); the seed columns,
# seed_summary and the agent comparisons are the same as with the default alone. It writes the
# same paths as the default: to keep both, run it in a copy of the checkout (with results/ and
# .snakemake/) and add --rerun-triggers mtime params input (a copied checkout looks changed to the
# code trigger; the params carry each rule's library-code digest). After the default it retrains
# nothing (selection, Q-table copies and test episodes only).

selection:
  unit: run
