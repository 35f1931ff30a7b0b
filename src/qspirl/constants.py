"""The agents' names, in one light module: the models, the tables and the figures all read them here;
and the names of the local hardware backends, which the config checks and the hardware run opens.

It imports nothing, so that drawing a layout (``GridNavEnv.render``) or planning the workflow does
not pull in the networks (torch) or the tables, and a change to those does not count as a change
to the code that draws.
"""

#: The five agents of the paper (§III-B), in the order its tables list them.
AGENTS: tuple[str, ...] = ("qtable", "mlp", "snn", "qmlp", "qsnn")
#: How the paper names each agent.
AGENT_LABELS: dict[str, str] = {"qtable": "Q-Table", "mlp": "MLP", "snn": "SNN", "qmlp": "QMLP", "qsnn": "QSNN"}

#: ``hardware.backend`` that skips the hardware run (paper §IV-D).
SKIP_BACKEND: str = "none"
#: The noiseless local simulator among the hardware backends: Aer, shot noise only.
NOISELESS_BACKEND: str = "aer"
#: The default hardware backend: the fake IBM Fez device, simulated here with its noise model.
DEFAULT_BACKEND: str = "fake_fez"

# ----------------------------------------------------------------------------------------------
# Shared constants (actions, reserved seeds, the VQC's size), light for the same reason: the
# environment, the networks, the tables, training, the CLI and the workflow import them from here.
# ----------------------------------------------------------------------------------------------

#: Action index → heading change in 45° units: −90°, −45°, 0, +45°, +90° (paper §III-A).
ACTION_TURNS: tuple[int, ...] = (-2, -1, 0, 1, 2)
#: The number of actions: the width of every Q-network's output and of the Q-table.
NUM_ACTIONS: int = len(ACTION_TURNS)
#: The action that keeps the heading (zero yaw): index 2.
FORWARD_ACTION: int = ACTION_TURNS.index(0)
#: Environment seeds reserved for validation and test (paper §III-E): training never uses them, and
#: they are the seed sets of ``config/config.yaml`` and of the command line's ``--seeds validation|test``.
VALIDATION_SEEDS: range = range(1000, 1100)
TEST_SEEDS: range = range(2000, 2100)
#: The paper's VQC (§III-B): q qubits and L layers, and the simulators that run it in training.
N_QUBITS: int = 8
N_LAYERS: int = 3
VQC_BACKENDS: tuple[str, ...] = ("torch", "pennylane")
#: The greedy protocols of the evaluation, the paper's first: argmax over all five actions
#: (§III-D's π), over the valid ones only (``evaluate.mask_invalid: true``).
PROTOCOLS: tuple[str, ...] = ("unmasked", "masked")


def protocol_of(mask_invalid: bool) -> str:
    """The protocol ``evaluate.mask_invalid`` names: ``masked`` or ``unmasked``."""
    return "masked" if mask_invalid else "unmasked"
