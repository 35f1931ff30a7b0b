# The input, params and resources functions of the render rules (render.smk, which includes this file).

from qspirl.pipeline.plan import family_agents, family_search_space


def curve_inputs(wildcards):
    """Named inputs of one env's training curves: each agent's selection and its runs' logs."""
    named = {}
    for agent in AGENT_NAMES:
        logs = selected(TRAINED.train_log, "logs", agent=agent, suffix=f"_{agent}")
        named |= logs(wildcards)
    return named


def curve_runs(wildcards):
    """Params: agent → [config id, seed] of its runs, aligned with its ``logs_<agent>`` input (``selected``)."""
    return {
        agent: [[cid, seed] for cid, seed in runs_of(wildcards.env, agent)]
        for agent in AGENT_NAMES
    }
