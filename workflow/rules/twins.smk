# Runs that another run of their env × agent trains to the bit (train.twins: copy; with neuron norse,
# f_max and Δt count only as their product) are neither trained nor converted nor validated: one job
# per env × agent writes each twin's three files, its Q-table and its validation episodes from its
# source's, with the twin's own hyperparameters (qspirl.training.twins). Its outputs hold no
# wildcards, so Snakemake takes it over run_qtable and validate for a twin's files, and a twin adds
# no job of its own (nor, under --profile slurm, a Slurm job).


include: "twins_functions.smk"


# A twin's files that its source's run_qtable and validate jobs write, copied with the trained three.
TWIN_COPIED = (rules.run_qtable.output.table, rules.validate.output.episodes)

for (env, agent), twins in TWINS.items():

    rule:
        """Write the twin runs of one env × agent, Q-tables and validation included, from the runs they train as."""
        name:
            f"twins_{env}_{agent}"
        input:
            twin_inputs(env, agent, twins),
        output:
            twin_outputs(env, agent, twins),
        log:
            f"results/logs/twins/{env}/{agent}.log",
        benchmark:
            f"results/benchmarks/twins/{env}/{agent}.tsv"
        priority: FOLLOW_UP_PRIORITY
        localrule: True
        conda:
            "../envs/qspirl.yaml"
        threads: 1
        params:
            twins=twin_params(env, agent, twins),
            code=library_code("twins.py"),
        script:
            "../scripts/twins.py"
