# The input, params and resources functions of the train rules (train.smk, which includes this file).


def run_hparams(wildcards):
    """Params: the hyperparameters of the job's config id (a config id not configured is an error)."""
    return PLAN.hparams_of(wildcards.env, wildcards.agent, wildcards.cfg)


def train_budget(key):
    """Resources: ``mem_mb`` or ``runtime`` (minutes) of one training job of the job's agent."""
    return lambda wildcards: config["resources"]["train"][wildcards.agent][key]
