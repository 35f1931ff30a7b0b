# The input, params and resources functions of the ablation rules (ablation.smk, which includes this file).

from qspirl.pipeline.plan import owns_table, variant_draws
from qspirl.pipeline.variants import (
    subject,
    variant_env,
    variant_hparams,
    variant_train,
)
from qspirl.training.bundles import RunSpec


def ablation_table(wildcards):
    """Input of a variant's test episodes: its own Q-table if it retrains or converts, else the default run's."""
    own = owns_table(VARIANTS.get(wildcards.variant))
    table = rules.ablation_qtable.output.table if own else rules.run_qtable.output.table
    return table.format(**wildcards)


def ablation_model(wildcards):
    """Input of a variant's Q-table: its own model if it retrains, else (a conversion variant) the default run's."""
    variant = VARIANTS[wildcards.variant]
    model = rules.ablation_train.output.model if variant.trains else TRAINED.model
    return model.format(**wildcards)


def ablation_runs(wildcards, output):
    """Params: the one run of a variant's train job (workflow/scripts/train.py takes a list of runs)."""
    hparams = variant_hparams(
        config, int(wildcards.env), wildcards.agent, VARIANTS[wildcards.variant]
    )
    spec = RunSpec(
        wildcards.agent, hparams, int(wildcards.seed), Path(output.model).parent
    )
    return [run_params(spec)]


def ablation_draws(wildcards):
    """Params: the encoding draws of a variant's Q-table (its own for a conversion variant)."""
    return variant_draws(config, VARIANTS[wildcards.variant])


def ledger_keys(wildcards=None):
    """Params: [variant, env, agent, seed] of every test-episode file, [env, agent, seed] of every
    validation one (Plan.ledger_keys)."""
    return PLAN.ledger_keys()


def ledger_inputs(wildcards):
    """Named inputs of the ledger: test episodes of every variant's runs, validation of the default's."""
    keys = ledger_keys()
    test = [
        rules.ablation_test.output.episodes.format(
            variant=name,
            env=env,
            agent=agent,
            cfg=subject(config, env, agent)[0],
            seed=seed,
        )
        for name, env, agent, seed in keys["test"]
    ]
    validation = [
        rules.validate.output.episodes.format(
            env=env, agent=agent, cfg=subject(config, env, agent)[0], seed=seed
        )
        for env, agent, seed in keys["validation"]
    ]
    return {"test": test, "validation": validation}
