# The hardware episode (paper §IV-D): the selected QSNN of grid size hardware.env (20 in the paper)
# plays one test seed with its VQC run on a Qiskit backend at every step (config `hardware`; an env
# not in envs or an agent not in agents skips it with a warning, backend `none` silently: `rule all`
# asks for HARDWARE_OUTPUTS through hardware_outputs() of hardware_figures_functions.smk, empty then). The selected
# run's model is picked from the candidates' models by the selection record (common.smk's
# `selected`), as the qtable rule picks its table.
# The noisy evaluation (rule noisy_eval, config `hardware.noisy_eval`; null: on for the local
# backends, off for IBM ones): the same QSNN's Q-table realised on the backend, every state's
# circuit run once in batched jobs (and once with shot noise alone), played on every test seed.
# Results are kept per backend (results/hardware/{backend}/, the tables named after it), so runs on
# fake ibm_fez, Aer and a real device stand side by side; the configured backend is the one `all`
# builds and the report shows. The backend's name and, for an IBM backend, its credentials are
# checked by the params function hardware_params (hardware_functions.smk) while the DAG is built: a refusal
# comes before any job starts, and Snakemake removes no output.


include: "hardware_functions.smk"


from snakemake.logging import logger

# Which selected run goes to the backend (config hardware.env and hardware.agent, the schema allows qsnn only).
HARDWARE_ENV = PLAN.hardware_env
HARDWARE_AGENT = PLAN.hardware_agent
HARDWARE_CONFIGURED = PLAN.hardware_configured
NOISY_EVAL = PLAN.noisy_eval
HARDWARE_DIR = "results/hardware/{backend}"
EPISODE_OUTPUTS = {
    "episode": f"{HARDWARE_DIR}/episode.parquet",
    "metrics": f"{HARDWARE_DIR}/metrics.json",
    "tex": "results/paper/hardware_{backend}.tex",
    "pdf": "results/paper/hardware_trajectory_{backend}.pdf",
    "png": "results/paper/hardware_trajectory_{backend}.png",
}
NOISY_OUTPUTS = {
    "summary": "results/tables/noisy_eval_{backend}.parquet",
    "tables": f"{HARDWARE_DIR}/noisy_qtables.npz",
    "exact": f"{HARDWARE_DIR}/noisy_eval_exact.parquet",
    "shot_noise": f"{HARDWARE_DIR}/noisy_eval_shot_noise.parquet",
    "device_noise": f"{HARDWARE_DIR}/noisy_eval_device_noise.parquet",
    "tex": "results/paper/noisy_eval_{backend}.tex",
}
HARDWARE_OUTPUTS = [
    path.format(backend=HARDWARE_BACKEND)
    for path in [
        *(EPISODE_OUTPUTS.values() if HARDWARE_CONFIGURED else []),
        *(NOISY_OUTPUTS.values() if NOISY_EVAL else []),
    ]
]

if PLAN.hardware_skipped_with_warning:
    logger.warning(
        f"hardware.backend is {config['hardware']['backend']!r} but the config trains no "
        f"{HARDWARE_AGENT} at env {HARDWARE_ENV}; the hardware outputs are skipped"
    )


if HARDWARE_CONFIGURED:

    rule hardware:
        """One test episode of the selected QSNN with its circuit run on a Qiskit backend (paper §IV-D)."""
        input:
            unpack(hardware_inputs),
        output:
            episode=EPISODE_OUTPUTS["episode"],
            metrics=EPISODE_OUTPUTS["metrics"],
            tex=EPISODE_OUTPUTS["tex"],
            pdf=EPISODE_OUTPUTS["pdf"],
            png=report(
                EPISODE_OUTPUTS["png"],
                caption="../report/hardware_trajectory.rst",
                category="Hardware",
            ),
        log:
            "results/logs/hardware/{backend}/hardware.log",
        benchmark:
            "results/benchmarks/hardware/{backend}/hardware.tsv"
        priority: FOLLOW_UP_PRIORITY
        conda:
            "../envs/qspirl.yaml"
        threads: 1
        params:
            runs=candidate_runs(HARDWARE_ENV, HARDWARE_AGENT),
            hardware=hardware_params,
            env_config=ENV_CONFIGS.get(HARDWARE_ENV),
            mask_invalid=config["evaluate"]["mask_invalid"],
            code=library_code("hardware.py"),
        script:
            "../scripts/hardware.py"


if NOISY_EVAL:

    rule noisy_eval:
        """The selected QSNN's Q-table realised on the backend, played on every test seed."""
        input:
            unpack(hardware_inputs),
        output:
            summary=NOISY_OUTPUTS["summary"],
            tables=NOISY_OUTPUTS["tables"],
            exact=NOISY_OUTPUTS["exact"],
            shot_noise=NOISY_OUTPUTS["shot_noise"],
            device_noise=NOISY_OUTPUTS["device_noise"],
            tex=report(
                NOISY_OUTPUTS["tex"],
                caption="../report/noisy_eval.rst",
                category="Hardware",
            ),
        log:
            "results/logs/hardware/{backend}/noisy_eval.log",
        benchmark:
            "results/benchmarks/hardware/{backend}/noisy_eval.tsv"
        priority: FOLLOW_UP_PRIORITY
        conda:
            "../envs/qspirl.yaml"
        threads: 1
        params:
            runs=candidate_runs(HARDWARE_ENV, HARDWARE_AGENT),
            hardware=hardware_params,
            env_config=ENV_CONFIGS.get(HARDWARE_ENV),
            seeds=TEST_SEEDS,
            protocol=PROTOCOL,
            code=library_code("noisy_eval.py"),
        script:
            "../scripts/noisy_eval.py"


if HARDWARE_OUTPUTS:

    # `snakemake hardware_all`: the configured backend's hardware results alone (the rules above
    # have the backend as a wildcard, so they cannot be targets by name).
    rule hardware_all:
        """The configured backend's hardware results alone (snakemake hardware_all)."""
        input:
            HARDWARE_OUTPUTS,
        localrule: True
