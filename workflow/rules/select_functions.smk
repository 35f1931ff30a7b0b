# The input, params and resources functions of the select rules (select.smk, which includes this file).


def selection_episodes():
    """Input function of the select rule, every candidate run's episodes on the selection split's seeds."""
    if config["selection"]["split"] == "test":
        return run_files(rules.run_test.output.episodes)
    return run_files(rules.validate.output.episodes)


def candidate_hparams(wildcards):
    """Params: config id → hyperparameters of the job's env × agent."""
    return CANDIDATES[(int(wildcards.env), wildcards.agent)]
