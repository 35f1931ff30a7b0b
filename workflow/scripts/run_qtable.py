"""Rules run_qtable and ablation_qtable: the (2560, 5) Q-table of one trained run, with its encoding seed and draws."""

from rule_setup import start

from qspirl.artefacts import provenance
from qspirl.training.conversion import build_qtable
from qspirl.training.qtable import save_qtable

log = start(snakemake, torch_threads=True)
seed, draws = snakemake.params.encoding_seed, snakemake.params.encoding_draws
table = build_qtable(snakemake.input.model, seed, snakemake.wildcards.agent, encoding_draws=draws)
conversion = {"encoding_seed": seed, "encoding_draws": draws}
meta = provenance({"model": snakemake.input.model, **conversion}, seed=seed)
save_qtable(snakemake.output.table, table, {**meta, **conversion})
log.info("wrote %s", snakemake.output.table)
