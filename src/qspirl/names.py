"""The agents' names, in one light module: the models, the tables and the figures all read them here.

It imports nothing, so that drawing a layout (``GridNavEnv.render``) or planning the workflow does
not pull in the networks (torch) or the tables, and a change to those does not count as a change
to the code that draws.
"""

#: The five agents of the paper (§III-B), in the order its tables list them.
AGENTS: tuple[str, ...] = ("qtable", "mlp", "snn", "qmlp", "qsnn")
#: How the paper names each agent.
AGENT_LABELS: dict[str, str] = {"qtable": "Q-Table", "mlp": "MLP", "snn": "SNN", "qmlp": "QMLP", "qsnn": "QSNN"}
