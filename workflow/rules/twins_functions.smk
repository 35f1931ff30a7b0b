# The input, output and params functions of the twins rules (twins.smk, which includes this file).


def twin_files(env, agent, runs):
    """A run's files that the twins job copies (RUN): the three trained ones, its Q-table and its validation."""
    return trained_files(env, agent, runs, [*vars(TRAINED).values(), *TWIN_COPIED])


def twin_outputs(env, agent, twins):
    """Output: the copied files of every twin run of an env × agent."""
    return twin_files(env, agent, twins)


def twin_inputs(env, agent, twins):
    """Input: the same files of every run that a twin of an env × agent copies."""
    return twin_files(env, agent, dict.fromkeys(twins.values()))


def twin_params(env, agent, twins):
    """Params: each twin run (as bundle_runs gives a run) with the directory of the run it copies."""
    return [
        {
            **run_params(PLAN.run_spec(env, agent, cid, seed)),
            "source": str(PLAN.run_dir(env, agent, *source)),
        }
        for (cid, seed), source in twins.items()
    ]
