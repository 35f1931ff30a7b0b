"""The QSNN's variational circuit as Qiskit draws it, and what transpiling it for the backend gives.

The circuit drawn is the one the hardware rule transpiles: :func:`qspirl.agents.vqc.qiskit_circuit` of the
selected QSNN's qubits and layers (paper §III-B; the hardware run of §IV-D), with its inputs
``x`` and the trained ``scaling`` and ``weights`` left as parameters, so every angle reads
``scaling·x + weights``. It is transpiled as the hardware rule does it
(:func:`qspirl.hardware.backends.open_backend`, :func:`qspirl.hardware.runner.transpiled_vqc`, the configured
optimisation level and transpiler seed), and the ISA circuit's depth, two-qubit gate count, gate
counts and layout are what :func:`qspirl.hardware.runner.circuit_metrics` reports for the hardware run.

The drawing is Qiskit's matplotlib drawer (``circuit.draw("mpl")``, which needs pylatexenc) on a
:class:`matplotlib.figure.Figure` of ours, never pyplot's: a first pass measures the drawing, the
second draws it on a figure of that size, as the drawer sizes its own figures.
"""

from __future__ import annotations

from . import qiskit_extra  # noqa: F401  (first: names the extra to install when Qiskit is missing)

# isort: split

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from matplotlib.figure import Figure
from qiskit import QuantumCircuit

from ..artefacts import write_atomic, write_json
from ..errors import import_extra
from ..report.figures import save_figure
from .backends import open_backend
from .config import HardwareConfig
from .runner import transpiled_vqc

#: Gate columns per row of the drawing before it folds onto the next row.
FOLD = 40
#: Inches per unit of the drawer's layout: what it uses when it sizes its own figure.
INCHES_PER_UNIT = 0.8361111
#: Width of the PNG in pixels (its resolution follows from the figure's width); the PDF is vector.
PNG_WIDTH_PX = 2400


@dataclass(frozen=True)
class CircuitSummary:
    """The logical circuit, its transpiled (ISA) form, and the numbers the caption and the JSON carry."""

    circuit: QuantumCircuit
    isa: QuantumCircuit
    metrics: dict[str, Any]


def transpiled_circuit(n_qubits: int, n_layers: int, config: HardwareConfig) -> CircuitSummary:
    """The VQC of ``n_qubits`` × ``n_layers`` and its ISA circuit for ``config``'s backend, as the hardware
    rule builds them."""
    backend = open_backend(config)
    vqc, isa, isa_metrics = transpiled_vqc(n_qubits, n_layers, backend, config)
    circuit = vqc.circuit
    metrics = {
        "backend": config.backend,
        "backend_name": backend.name,
        "optimization_level": config.optimization_level,
        "seed_transpiler": config.seed_transpiler,
        "n_qubits": int(n_qubits),
        "n_layers": int(n_layers),
        "logical_depth": int(circuit.depth()),
        "logical_count_ops": {name: int(count) for name, count in circuit.count_ops().items()},
        "n_parameters": len(circuit.parameters),
        **isa_metrics,
    }
    return CircuitSummary(circuit, isa, metrics)


def circuit_figure(circuit: QuantumCircuit, fold: int = FOLD) -> Figure:
    """``circuit`` drawn by Qiskit's matplotlib drawer, on a figure sized to the drawing."""
    import_extra("pylatexenc", "hardware", "Qiskit's circuit drawer (circuit.draw('mpl'))")
    probe = Figure()
    ax = probe.add_axes((0.0, 0.0, 1.0, 1.0))
    circuit.draw("mpl", ax=ax, fold=fold)
    (left, right), (bottom, top) = ax.get_xlim(), ax.get_ylim()
    size = ((right - left) * INCHES_PER_UNIT, (top - bottom) * INCHES_PER_UNIT)
    figure = Figure(figsize=size)
    circuit.draw("mpl", ax=figure.add_axes((0.0, 0.0, 1.0, 1.0)), fold=fold)
    return figure


def _ops(counts: Mapping[str, int]) -> str:
    """'cz 204, rz 712, sx 406'."""
    return ", ".join(f"{name} {count}" for name, count in sorted(counts.items()))


def circuit_caption(metrics: Mapping[str, Any]) -> str:
    """The report's caption (reStructuredText): what is drawn, and the transpiled circuit's numbers."""
    layout = metrics["layout"]
    return (
        f"The QSNN's variational circuit ({metrics['n_qubits']} qubits, {metrics['n_layers']} layers, "
        f"{metrics['n_parameters']} parameters: inputs x, trained scaling and weights; every angle is "
        "scaling·x + weights), as Qiskit draws it: Hadamards, then per layer a ring of controlled rotations "
        "(each PennyLane CRot written as CRZ, CRY, CRZ), Hadamards between layers; no measurement is drawn "
        "(the Estimator estimates ⟨Z⟩ of every qubit). "
        f"Logical depth {metrics['logical_depth']} ({_ops(metrics['logical_count_ops'])}). "
        f"Transpiled for ``{metrics['backend']}`` ({metrics['backend_name']}, optimization level "
        f"{metrics['optimization_level']}, transpiler seed {metrics['seed_transpiler']}) as the hardware rule does: "
        f"**depth {metrics['transpiled_depth']}, {metrics['two_qubit_gates']} two-qubit gates** "
        f"({_ops(metrics['count_ops'])}), on physical qubits {layout['physical_qubits']} "
        f"(initial layout {layout['initial']}).\n"
    )


def write_circuit_outputs(
    summary: CircuitSummary,
    meta: Mapping[str, Any],
    pdf_path: str | Path,
    png_path: str | Path,
    metrics_path: str | Path,
    caption_path: str | Path,
) -> None:
    """The drawing (PDF, PNG), the numbers (JSON, with ``meta`` as provenance) and the caption, each atomically."""
    figure = circuit_figure(summary.circuit)
    save_figure(figure, pdf_path, png_path, dpi=min(200, round(PNG_WIDTH_PX / figure.get_figwidth())))
    write_json(metrics_path, {**summary.metrics, "provenance": dict(meta)})
    text = circuit_caption(summary.metrics)
    write_atomic(caption_path, lambda tmp: tmp.write_text(text, encoding="utf-8"))
