# The input, params and resources functions of the hardware rules (hardware.smk, which includes this file).

from qspirl.pipeline.plan import hardware_settings


def hardware_params(wildcards):
    """Params: the hardware section for the job's backend, without hardware.env and hardware.agent
    (refused for a bad name or a missing token)."""
    return hardware_settings(config["hardware"], wildcards.backend)


def hardware_inputs(wildcards):
    """Named inputs of the hardware rules (hardware.smk): the selected QSNN's Q-table and selection, and
    every candidate's model; none when skipped."""
    if not HARDWARE_CONFIGURED or HARDWARE_BACKEND == "none":
        return {}
    models = selected(TRAINED.model, "models", HARDWARE_ENV, HARDWARE_AGENT)
    table = rules.qtable.output.table.format(env=HARDWARE_ENV, agent=HARDWARE_AGENT)
    return {"table": table, **models(wildcards)}
