"""Rule aggregate: the main results table, one row per env × agent, with its seed statistics."""

from rule_setup import start

from qspirl.artefacts import provenance, read_json, read_parquet, write_parquet
from qspirl.evaluation.stats import of_seed_protocol
from qspirl.report.tables import results_table

log = start(snakemake)
keys = [(int(env), agent) for env, agent in snakemake.params.pairs]
episodes = {key: read_parquet(path) for key, path in zip(keys, snakemake.input.episodes, strict=True)}
selections = {key: read_json(path) for key, path in zip(keys, snakemake.input.selections, strict=True)}
protocol = snakemake.params.protocol
seeds = of_seed_protocol(read_parquet(snakemake.input.seeds), protocol, "seed summary")
table = results_table(episodes, selections, seeds, protocol)
write_parquet(snakemake.output.table, table, provenance({"inputs": list(snakemake.input.episodes)}))
log.info("%d rows", len(table))
