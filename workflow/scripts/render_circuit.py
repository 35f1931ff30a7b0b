"""Rule render_circuit: the selected QSNN's circuit drawn by Qiskit, and its transpiled depth and gate counts."""

import logging

from rule_setup import start

from qspirl.agents.hparams import build_params
from qspirl.artefacts import provenance, read_json
from qspirl.hardware.circuit_figure import transpiled_circuit, write_circuit_outputs
from qspirl.hardware.config import HardwareConfig

log = start(snakemake)
logging.getLogger("qiskit").setLevel(logging.WARNING)  # not every transpiler pass in the log
config = HardwareConfig.from_dict(snakemake.params.hardware)
record = read_json(snakemake.input.selection)
hparams = build_params(record["agent"], record["hparams"])
summary = transpiled_circuit(hparams.n_qubits, hparams.n_layers, config)
meta = provenance({"selection": snakemake.input.selection, "config": record["config"], "hardware": config.to_dict()})
out = snakemake.output
write_circuit_outputs(summary, meta, out.pdf, out.png, out.metrics, out.caption)
log.info("depth %s, two-qubit gates %s", summary.metrics["transpiled_depth"], summary.metrics["two_qubit_gates"])
