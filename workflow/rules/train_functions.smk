# The output, params and resources functions of the train rules (train.smk, which includes this file).

from qspirl.pipeline.plan import bundle_budget, train_cost, train_priority

# The bundle's checkpoint file in its first run's directory: qspirl.training.trainer.CHECKPOINT_NAME,
# spelled here because planning imports no torch (tests/test_workflow.py holds the two equal).
CHECKPOINT = "checkpoint.pt"


def trained_files(env, agent, runs, patterns=None):
    """The three files (TRAINED), or those of ``patterns`` (RUN paths), of every run (config id, seed) of an env × agent."""
    return [
        pattern.format(env=env, agent=agent, cfg=cid, seed=seed)
        for cid, seed in runs
        for pattern in patterns or vars(TRAINED).values()
    ]


def bundle_outputs(bundle):
    """Output: the three files of every run of ``bundle``, where one run's job wrote them (RUN)."""
    return trained_files(bundle.env, bundle.agent, bundle.members)


def bundle_priority(bundle):
    """Priority: the checkpointed bundles first, then the longest by estimated CPU time
    (qspirl.pipeline.plan.train_priority, train_cost)."""
    first = PLAN.run_dir(bundle.env, bundle.agent, *bundle.members[0])
    hparams = [
        PLAN.hparams_of(bundle.env, bundle.agent, cid) for cid, _ in bundle.members
    ]
    cost = train_cost(bundle.agent, bundle.env, hparams, TRAIN_CONFIG["episodes"])
    return train_priority(cost, (first / CHECKPOINT).exists())


def bundle_runs(bundle):
    """Params: agent, hyperparameters, seed and run directory of every run of ``bundle``, in order."""
    return [
        run_params(PLAN.run_spec(bundle.env, bundle.agent, cid, seed))
        for cid, seed in bundle.members
    ]


def run_params(spec):
    """One run of a train job's ``runs`` param (what workflow/scripts/train.py makes a RunSpec of)."""
    return {
        "agent": spec.agent,
        "hparams": dict(spec.hparams),
        "seed": spec.seed,
        "out_dir": str(spec.out_dir),
    }


def bundle_budget_of(bundle, key):
    """Resources: ``mem_mb`` or ``runtime`` (minutes) of ``bundle``'s job (qspirl.pipeline.plan.bundle_budget)."""
    one_run = config["resources"]["train"][bundle.agent]
    return bundle_budget(one_run, len(bundle.members))[key]


def train_budget(key):
    """Resources: ``mem_mb`` or ``runtime`` (minutes) of one run of the job's agent (ablation_train)."""
    return lambda wildcards: config["resources"]["train"][wildcards.agent][key]
