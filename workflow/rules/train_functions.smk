# The input, params and resources functions of the train rules (train.smk, which includes this file).


def run_hparams(wildcards):
    """Params: the hyperparameters of the job's config id (a config id not configured is an error)."""
    found = CANDIDATES.get((int(wildcards.env), wildcards.agent), {})
    if wildcards.cfg not in found:
        raise ValueError(
            f"config {wildcards.cfg!r} is not a candidate of {wildcards.agent} at env "
            f"{wildcards.env}; configured: {', '.join(found) or 'none'}"
        )
    return found[wildcards.cfg]


def train_budget(key):
    """Resources: ``mem_mb`` or ``runtime`` (minutes) of one training job of the job's agent."""
    return lambda wildcards: config["resources"]["train"][wildcards.agent][key]
