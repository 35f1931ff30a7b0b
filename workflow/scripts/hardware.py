"""Rule hardware: the selected QSNN's test episode with its VQC on a Qiskit backend (SPEC §7)."""

import logging

from rule_setup import start

from qspirl.artefacts import provenance, read_json
from qspirl.env import EnvConfig
from qspirl.hardware import HardwareConfig, run_hardware_episode, skipped_run, write_outputs
from qspirl.qtable import load_model, load_qtable, network_from_payload
from qspirl.select import run_id

log = start(snakemake, torch_threads=True)
logging.getLogger("qiskit").setLevel(logging.WARNING)  # not every transpiler pass in the log
config = HardwareConfig.from_dict(snakemake.params.hardware)
env_config = EnvConfig.from_dict(snakemake.params.env_config)
meta = {"hardware": config.to_dict(), "env": env_config.to_dict()}
if config.skipped:
    run = skipped_run(config)
else:
    models = {run_id(cid, seed): path for (cid, seed), path in zip(snakemake.params.runs, snakemake.input.models)}
    model = models[read_json(snakemake.input.selection)["winner"]]
    table, table_meta = load_qtable(snakemake.input.table)
    network = network_from_payload(load_model(model))
    run = run_hardware_episode(network, table, env_config, config, table_meta["encoding_seed"], snakemake.threads)
    meta.update(model=model, table=snakemake.input.table, encoding_seed=table_meta["encoding_seed"])
out = snakemake.output
write_outputs(run, env_config, provenance(meta, seed=config.seed), out.episode, out.metrics, out.tex, out.pdf, out.png)
log.info("%s", {key: run.metrics.get(key) for key in ("backend", "outcome", "steps", "action_agreement", "seconds")})
