"""Rule noisy_eval: the selected QSNN's Q-table realised on the backends, played on every test seed."""

import logging

from rule_setup import start

from qspirl.artefacts import provenance, read_json
from qspirl.env import EnvConfig
from qspirl.hardware import NOISY_CONDITIONS, HardwareConfig, run_noisy_eval, write_noisy_outputs
from qspirl.qtable import load_model, load_qtable, network_from_payload
from qspirl.select import run_id

log = start(snakemake, torch_threads=True)
logging.getLogger("qiskit").setLevel(logging.WARNING)  # not every transpiler pass in the log
config = HardwareConfig.from_dict(snakemake.params.hardware)
env_config = EnvConfig.from_dict(snakemake.params.env_config)
models = {run_id(cid, seed): path for (cid, seed), path in zip(snakemake.params.runs, snakemake.input.models)}
model = models[read_json(snakemake.input.selection)["winner"]]
table, table_meta = load_qtable(snakemake.input.table)
network = network_from_payload(load_model(model))
seeds = snakemake.params.seeds
result = run_noisy_eval(network, table, env_config, config, table_meta["encoding_seed"], seeds, snakemake.threads)
meta = {"hardware": config.to_dict(), "env": env_config.to_dict(), "model": model, "table": snakemake.input.table,
        "encoding_seed": table_meta["encoding_seed"], "seeds": list(seeds)}  # fmt: skip
out = snakemake.output
episode_paths = {condition: out[condition] for condition in NOISY_CONDITIONS}
write_noisy_outputs(result, provenance(meta), out.summary, out.tables, episode_paths, out.tex)
log.info("%s", result.summary[["condition", "sr", "spl", "changed_actions", "seconds"]].to_dict("records"))
