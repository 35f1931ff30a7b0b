# The input, params and resources functions of the aggregate rules (aggregate.smk, which includes this file).


def seed_episodes(env, agent, seed):
    """Test episodes of the selected config's run with training ``seed`` (the reported one: rule evaluate's)."""
    if REPORTED_SEED is not None and int(seed) == REPORTED_SEED:
        return rules.evaluate.output.episodes.format(env=env, agent=agent)
    return rules.evaluate_seed.output.episodes.format(env=env, agent=agent, seed=seed)


def seed_keys():
    """[env, agent, training seed] of every selected config's every run (Plan.seed_keys)."""
    return PLAN.seed_keys()


def seed_episode_files():
    """The test episodes of every selected config's every run, aligned with ``seed_keys``."""
    return [seed_episodes(env, agent, seed) for env, agent, seed in seed_keys()]
