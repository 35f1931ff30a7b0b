"""The hardware run (paper §IV-D): one test episode of a QSNN with its VQC on a Qiskit backend.

The classical layers run on the CPU; at every step the circuit runs on the backend and the action
is the argmax of the Q-values computed from the measured ⟨Z_i⟩, online, beside the exact branch
(the Q-table's rows). The noisy evaluation plays the Q-table realised on the backend on every test
seed. The rooms, one idea each:

- :mod:`.config`: the ``hardware`` section of the config (:class:`HardwareConfig`);
- :mod:`.exact`: the classical layers and the exact branch, drawn as the Q-table's;
- :mod:`.backends`: opening a backend, transpiling for it, the fake devices' local noise;
- :mod:`.runner`: the Estimator runs, and the set-up both runs share;
- :mod:`.episode`: the online episode (:func:`run_hardware_episode`);
- :mod:`.noisy`: the noisy Q-table over the test set (:func:`run_noisy_eval`);
- :mod:`.outputs`: Parquet, JSON, LaTeX and the figure.

Every public name of those modules is importable from here. The package needs the ``hardware``
extra: without Qiskit, importing it is a MissingExtraError naming ``pip install 'qspirl[hardware]'``.
"""

from ..errors import import_extra

for _module in ("qiskit", "qiskit_aer", "qiskit_ibm_runtime"):  # before any module below imports them
    import_extra(_module, "hardware", "the hardware run (qspirl.hardware)")
del _module

from .backends import (
    DENSITY_MATRIX_MAX_QUBITS,
    active_qubits,
    device_noise_model,
    execution_mode,
    fake_backend,
    layout_of,
    local_simulator,
    open_backend,
    transpile_vqc,
    two_qubit_gate_count,
)
from .config import CHANNELS, HardwareConfig
from .episode import (
    STEP_COLUMNS,
    HardwarePolicy,
    HardwareRun,
    episode_env,
    episode_metrics,
    run_hardware_episode,
    skipped_run,
)
from .exact import (
    SelectedModel,
    check_matches_table,
    check_qsnn,
    circuit_inputs,
    exact_outputs,
    head_q,
    head_qs,
    load_selected,
    network_angles,
)
from .noisy import (
    EXACT_BACKEND,
    LOCAL_JOB_STATES,
    NOISY_COLUMNS,
    NOISY_CONDITIONS,
    NOISY_LABELS,
    NOISY_METHOD,
    NoisyEval,
    NoisyTable,
    backend_table,
    batch_seed,
    job_chunks,
    noisy_summary_row,
    run_noisy_eval,
)
from .outputs import hardware_figure, hardware_latex, noisy_latex, write_noisy_outputs, write_outputs
from .runner import (
    CircuitRunner,
    Setup,
    circuit_metrics,
    circuit_runner,
    precision_for,
    set_up,
    shot_seed,
    transpiled_vqc,
)

__all__ = [
    "CHANNELS", "DENSITY_MATRIX_MAX_QUBITS", "EXACT_BACKEND", "LOCAL_JOB_STATES", "NOISY_COLUMNS",
    "NOISY_CONDITIONS", "NOISY_LABELS", "NOISY_METHOD", "STEP_COLUMNS", "CircuitRunner", "HardwareConfig",
    "HardwarePolicy", "HardwareRun", "NoisyEval", "NoisyTable", "SelectedModel", "Setup", "active_qubits",
    "backend_table", "batch_seed", "check_matches_table", "check_qsnn", "circuit_inputs", "circuit_metrics",
    "circuit_runner", "device_noise_model", "episode_env", "episode_metrics", "exact_outputs", "execution_mode",
    "fake_backend", "hardware_figure", "hardware_latex", "head_q", "head_qs", "job_chunks", "layout_of",
    "load_selected", "local_simulator", "network_angles", "noisy_latex", "noisy_summary_row", "open_backend",
    "precision_for", "run_hardware_episode", "run_noisy_eval", "set_up", "shot_seed", "skipped_run",
    "transpile_vqc", "transpiled_vqc", "two_qubit_gate_count", "write_noisy_outputs", "write_outputs",
]  # fmt: skip
