"""Rule noisy_eval: the selected QSNN's Q-table realised on the backends, played on every test seed."""

import logging
import sys

from rule_setup import start

from qspirl.artefacts import provenance
from qspirl.env.grid import EnvConfig
from qspirl.hardware.config import HardwareConfig
from qspirl.hardware.exact import load_selected
from qspirl.hardware.noisy import NOISY_CONDITIONS, run_noisy_eval
from qspirl.hardware.outputs import write_noisy_outputs

log = start(snakemake, torch_threads=True)
for chatty in ("qiskit", "qiskit_ibm_runtime"):  # not every transpiler pass, nor a second line per job, in the log
    logging.getLogger(chatty).setLevel(logging.WARNING)
config = HardwareConfig.from_dict(snakemake.params.hardware)
env_config = EnvConfig.from_dict(snakemake.params.env_config)
chosen = load_selected(snakemake.params.runs, snakemake.input.models, snakemake.input.selection, snakemake.input.table)
seeds = snakemake.params.seeds
# every batch and job id is logged into the rule's log (see start); a progress bar only on a terminal
result = run_noisy_eval(
    chosen.network,
    chosen.table,
    env_config,
    config,
    chosen.encoding_seed,
    seeds,
    snakemake.threads,
    protocol=snakemake.params.protocol,
    progress=sys.stderr.isatty(),
)
meta = {
    "hardware": config.to_dict(),
    "env": env_config.to_dict(),
    "model": chosen.model,
    "table": snakemake.input.table,
    "encoding_seed": chosen.encoding_seed,
    "seeds": list(seeds),
}
out = snakemake.output
episode_paths = {condition: out[condition] for condition in NOISY_CONDITIONS}
write_noisy_outputs(result, provenance(meta), out.summary, out.tables, episode_paths, out.tex)
log.info("%s", result.summary[["condition", "sr", "spl", "changed_actions", "seconds"]].to_dict("records"))
