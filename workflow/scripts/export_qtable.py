"""Rules qtable and seed_qtable: a selected run's Q-table, with the selection it came from in its metadata.

Rule qtable copies the reported run (the selection's winner); seed_qtable the winning config's run
with the job's training seed.
"""

from rule_setup import start

from qspirl.artefacts import read_json
from qspirl.evaluation.selection import winner_file
from qspirl.training.qtable import load_qtable, save_qtable

log = start(snakemake)
selection = read_json(snakemake.input.selection)
seed = int(snakemake.wildcards.get("seed", selection["seed"]))
source = winner_file(selection, snakemake.params.runs, snakemake.input.tables, seed)
table, meta = load_qtable(source)
keys = ("env", "agent", "config", "seed", "hparams", "met_threshold", "below_threshold", "threshold")
record = {**{key: selection[key] for key in keys}, "seed": seed}
save_qtable(snakemake.output.table, table, {**meta, "source": source, "selection": record})
log.info("copied %s", source)
