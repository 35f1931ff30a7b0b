# The hardware episode (SPEC §7): the selected 20×20 QSNN plays one test seed with its VQC run on
# a Qiskit backend at every step (config `hardware`; backend `none` skips it). The Snakefile
# includes this file when it exists, and `rule all` asks for HARDWARE_OUTPUTS through
# hardware_outputs() of common.smk. The selected run's model is picked from the candidates' models
# by the selection record, as the qtable rule picks its table.

HARDWARE_ENV = 20
HARDWARE_AGENT = "qsnn"
HARDWARE_CONFIGURED = HARDWARE_ENV in ENVS and HARDWARE_AGENT in AGENT_NAMES
HARDWARE_OUTPUTS = (
    [
        "results/hardware/episode.parquet",
        "results/hardware/metrics.json",
        "results/paper/hardware.tex",
        "results/paper/hardware_trajectory.pdf",
        "results/paper/hardware_trajectory.png",
    ]
    if HARDWARE_CONFIGURED
    else []
)

if not HARDWARE_CONFIGURED and config["hardware"]["backend"] != "none":
    logger.warning(
        f"hardware.backend is {config['hardware']['backend']!r} but the config trains no "
        f"{HARDWARE_AGENT} at env {HARDWARE_ENV}; the hardware outputs are skipped"
    )

# The selected QSNN's Q-table and selection, and every candidate's model; none when skipped.
HARDWARE_INPUTS = (
    {
        "table": f"results/qtables/{HARDWARE_ENV}/{HARDWARE_AGENT}.npz",
        "selection": f"results/selected/{HARDWARE_ENV}/{HARDWARE_AGENT}.json",
        "models": candidate_files(HARDWARE_ENV, HARDWARE_AGENT, "model.pt"),
    }
    if HARDWARE_CONFIGURED and config["hardware"]["backend"] != "none"
    else {}
)

if HARDWARE_CONFIGURED:

    rule hardware:
        input:
            **HARDWARE_INPUTS,
        output:
            episode="results/hardware/episode.parquet",
            metrics="results/hardware/metrics.json",
            tex="results/paper/hardware.tex",
            pdf="results/paper/hardware_trajectory.pdf",
            png=report(
                "results/paper/hardware_trajectory.png",
                caption="../report/hardware_trajectory.rst",
                category="Hardware",
            ),
        log:
            "results/logs/hardware/hardware.log",
        benchmark:
            "results/benchmarks/hardware/hardware.tsv"
        conda:
            "../envs/qspirl.yaml"
        threads: 1
        params:
            runs=[[cid, seed] for cid, seed in runs_of(HARDWARE_ENV, HARDWARE_AGENT)],
            hardware=config["hardware"],
            env_config=ENV_CONFIGS.get(HARDWARE_ENV),
        script:
            "../scripts/hardware.py"
