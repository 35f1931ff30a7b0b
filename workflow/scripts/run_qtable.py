"""Rule run_qtable: the (2560, 5) Q-table of one trained run, with its encoding seed."""

from rule_setup import start

from qspirl.artefacts import provenance
from qspirl.qtable import build_qtable, save_qtable

log = start(snakemake, torch_threads=True)
seed = snakemake.params.encoding_seed
table = build_qtable(snakemake.input.model, seed, snakemake.wildcards.agent)
meta = provenance({"model": snakemake.input.model, "encoding_seed": seed}, seed=seed)
save_qtable(snakemake.output.table, table, {**meta, "encoding_seed": seed})
log.info("wrote %s", snakemake.output.table)
