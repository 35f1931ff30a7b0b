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

#: ``hardware.backend`` that skips the hardware run (paper §IV-E).
SKIP_BACKEND: str = "none"
#: The noiseless local simulator among the hardware backends: Aer, shot noise only.
NOISELESS_BACKEND: str = "aer"
#: The default hardware backend: the fake IBM Fez device, simulated here with its noise model.
DEFAULT_BACKEND: str = "fake_fez"
