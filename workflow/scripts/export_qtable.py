"""Rule qtable: the selected run's Q-table, with the selection it came from in its metadata."""

from rule_setup import start

from qspirl.artefacts import read_json
from qspirl.qtable import load_qtable, save_qtable
from qspirl.select import run_id

log = start(snakemake)
selection = read_json(snakemake.input.selection)
tables = {run_id(config, seed): path for (config, seed), path in zip(snakemake.params.runs, snakemake.input.tables)}
source = tables[selection["winner"]]
table, meta = load_qtable(source)
keys = ("env", "agent", "config", "seed", "hparams", "met_threshold", "below_threshold", "threshold")
save_qtable(snakemake.output.table, table, {**meta, "source": source, "selection": {k: selection[k] for k in keys}})
log.info("copied %s", source)
