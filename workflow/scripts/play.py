"""Rules validate, run_test, evaluate: one greedy episode of a Q-table per protocol and seed, one Parquet row each."""

from rule_setup import start

from qspirl.artefacts import provenance, write_parquet
from qspirl.env.grid import EnvConfig
from qspirl.evaluation.evaluate import evaluate_policy
from qspirl.training.qtable import load_qtable

log = start(snakemake)
table, table_meta = load_qtable(snakemake.input.table)
env_config = EnvConfig.from_dict(snakemake.params.env_config)
episodes = evaluate_policy(table, env_config, snakemake.params.seeds)
config = {
    "table": snakemake.input.table,
    "seed_set": snakemake.params.seed_set,
    "seeds": list(snakemake.params.seeds),
    "env": env_config.to_dict(),
    "encoding_seed": table_meta.get("encoding_seed"),
    "encoding_draws": table_meta.get("encoding_draws", 1),
    "protocols": sorted(set(episodes["protocol"])),
}
write_parquet(snakemake.output.episodes, episodes, provenance(config))
for protocol, frame in episodes.groupby("protocol", sort=False):
    log.info("%s: %d episodes, %d successful", protocol, len(frame), int(frame["success"].sum()))
