"""Rule hardware: the selected QSNN's test episode with its VQC on a Qiskit backend (paper §IV-D)."""

import logging
import sys

from rule_setup import start

from qspirl.artefacts import provenance
from qspirl.env.grid import EnvConfig
from qspirl.hardware.config import HardwareConfig
from qspirl.hardware.episode import run_hardware_episode, skipped_run
from qspirl.hardware.exact import load_selected
from qspirl.hardware.outputs import write_outputs

log = start(snakemake, torch_threads=True)
for chatty in ("qiskit", "qiskit_ibm_runtime"):  # not every transpiler pass, nor a second line per job, in the log
    logging.getLogger(chatty).setLevel(logging.WARNING)
config = HardwareConfig.from_dict(snakemake.params.hardware)
env_config = EnvConfig.from_dict(snakemake.params.env_config)
meta = {"hardware": config.to_dict(), "env": env_config.to_dict()}
if config.skipped:
    run = skipped_run(config)
else:
    chosen = load_selected(
        snakemake.params.runs, snakemake.input.models, snakemake.input.selection, snakemake.input.table
    )
    # every step and job id is logged into the rule's log (see start); a progress bar only on a terminal
    run = run_hardware_episode(
        chosen.network,
        chosen.table,
        env_config,
        config,
        chosen.encoding_seed,
        snakemake.threads,
        mask_invalid=snakemake.params.mask_invalid,
        progress=sys.stderr.isatty(),
    )
    meta.update(model=chosen.model, table=snakemake.input.table, encoding_seed=chosen.encoding_seed)
out = snakemake.output
write_outputs(run, env_config, provenance(meta, seed=config.seed), out.episode, out.metrics, out.tex, out.pdf, out.png)
log.info("%s", {key: run.metrics.get(key) for key in ("backend", "outcome", "steps", "action_agreement", "seconds")})
