# The hardware episode (SPEC §7): the selected 20×20 QSNN plays one test seed with its VQC run on
# a Qiskit backend at every step (config `hardware`; backend `none` skips it). The Snakefile
# includes this file when it exists, and `rule all` asks for HARDWARE_OUTPUTS through
# hardware_outputs() of common.smk. The selected run's model is picked from the candidates' models
# by the selection record, as the qtable rule picks its table.
# The noisy evaluation (rule noisy_eval, config `hardware.noisy_eval`; null: on for the local
# backends, off for IBM ones): the same QSNN's Q-table realised on the backend, every state's
# circuit run once in batched jobs (and once with shot noise alone), played on every test seed.

from qspirl.config import noisy_eval_enabled

HARDWARE_ENV = 20
HARDWARE_AGENT = "qsnn"
HARDWARE_CONFIGURED = HARDWARE_ENV in ENVS and HARDWARE_AGENT in AGENT_NAMES
NOISY_EVAL = HARDWARE_CONFIGURED and noisy_eval_enabled(config["hardware"])
# Key-sorted, so that reordering the YAML (or a tool that sorts keys) triggers no rerun.
HARDWARE_PARAMS = dict(sorted(config["hardware"].items()))
NOISY_OUTPUTS = [
    "results/tables/noisy_eval.parquet",
    "results/hardware/noisy_qtables.npz",
    "results/hardware/noisy_eval_exact.parquet",
    "results/hardware/noisy_eval_shot_noise.parquet",
    "results/hardware/noisy_eval_device_noise.parquet",
    "results/paper/noisy_eval.tex",
]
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
) + (NOISY_OUTPUTS if NOISY_EVAL else [])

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
            hardware=HARDWARE_PARAMS,
            env_config=ENV_CONFIGS.get(HARDWARE_ENV),
            mask_invalid=config["evaluate"]["mask_invalid"],
        script:
            "../scripts/hardware.py"


if NOISY_EVAL:

    rule noisy_eval:
        input:
            **HARDWARE_INPUTS,
        output:
            summary="results/tables/noisy_eval.parquet",
            tables="results/hardware/noisy_qtables.npz",
            exact="results/hardware/noisy_eval_exact.parquet",
            shot_noise="results/hardware/noisy_eval_shot_noise.parquet",
            device_noise="results/hardware/noisy_eval_device_noise.parquet",
            tex=report(
                "results/paper/noisy_eval.tex",
                caption="../report/noisy_eval.rst",
                category="Hardware",
            ),
        log:
            "results/logs/hardware/noisy_eval.log",
        benchmark:
            "results/benchmarks/hardware/noisy_eval.tsv"
        conda:
            "../envs/qspirl.yaml"
        threads: 2
        params:
            runs=[[cid, seed] for cid, seed in runs_of(HARDWARE_ENV, HARDWARE_AGENT)],
            hardware=HARDWARE_PARAMS,
            env_config=ENV_CONFIGS.get(HARDWARE_ENV),
            seeds=TEST_SEEDS,
            mask_invalid=config["evaluate"]["mask_invalid"],
        script:
            "../scripts/noisy_eval.py"
