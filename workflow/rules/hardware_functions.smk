# The input, params and resources functions of the hardware rules (hardware.smk, which includes this file).

from qspirl.hardware.backend_names import hardware_for


def hardware_params(wildcards):
    """Params: the hardware section for the job's backend (refused for a bad name or a missing token)."""
    return hardware_for(config["hardware"], wildcards.backend)


def hardware_inputs(wildcards):
    """Named inputs of the hardware rules (hardware.smk): the selected QSNN's Q-table and selection, and
    every candidate's model; none when skipped."""
    if not HARDWARE_CONFIGURED or HARDWARE_BACKEND == "none":
        return {}
    models = selected(rules.train.output.model, "models", HARDWARE_ENV, HARDWARE_AGENT)
    table = rules.qtable.output.table.format(env=HARDWARE_ENV, agent=HARDWARE_AGENT)
    return {"table": table, **models(wildcards)}
