# The input, params and resources functions of the render rules (render.smk, which includes this file).

from qspirl.pipeline.config import search_space
from qspirl.report.tables import FAMILIES


def family_agents():
    """The agents the hyperparameter table reports."""
    return [agent for family in FAMILIES for agent in family[1:]]


def family_search_space():
    """Params: group label → searched values per hyperparameter (classical and quantum together)."""
    return {
        group: search_space(config, [classical, quantum])
        for group, classical, quantum in FAMILIES
    }


def curve_inputs(wildcards):
    """Named inputs of one env's training curves: each agent's selection and its runs' logs."""
    named = {}
    for agent in AGENT_NAMES:
        logs = selected(
            rules.train.output.train_log, "logs", agent=agent, suffix=f"_{agent}"
        )
        named |= logs(wildcards)
    return named


def curve_runs(wildcards):
    """Params: agent → [config id, seed] of its runs, aligned with its ``logs_<agent>`` input (``selected``)."""
    return {
        agent: [[cid, seed] for cid, seed in runs_of(wildcards.env, agent)]
        for agent in AGENT_NAMES
    }
