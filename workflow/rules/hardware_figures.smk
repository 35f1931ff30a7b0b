# Figures of the hardware rules' circuit and of the noisy evaluation (hardware.smk), under the same
# conditions: the Snakefile includes this file after hardware.smk, and `rule all` asks for
# HARDWARE_FIGURES through hardware_outputs() (hardware_figures_functions.smk; none with backend `none`).
# The circuit's caption carries numbers known only once the job has transpiled it (depth, two-qubit
# gates), so the job writes it; the report reads it when it is built. Its path is the configured
# backend's: the only one whose figures `all`, and so the report, include.


include: "hardware_figures_functions.smk"


CIRCUIT_OUTPUTS = {
    "pdf": "results/paper/circuit_{backend}.pdf",
    "png": "results/paper/circuit_{backend}.png",
    "metrics": f"{HARDWARE_DIR}/circuit.json",
    "caption": f"{HARDWARE_DIR}/circuit_caption.rst",
}
NOISY_FIGURE_OUTPUTS = {
    "pdf": "results/paper/noisy_eval_{backend}.pdf",
    "png": "results/paper/noisy_eval_{backend}.png",
}
HARDWARE_FIGURES = [
    path.format(backend=HARDWARE_BACKEND)
    for path in [
        *(CIRCUIT_OUTPUTS.values() if HARDWARE_CONFIGURED else []),
        *(NOISY_FIGURE_OUTPUTS.values() if NOISY_EVAL else []),
    ]
]


if HARDWARE_CONFIGURED:

    rule render_circuit:
        """The transpiled circuit of the hardware run drawn, with its metrics."""
        input:
            selection=f"results/selected/{HARDWARE_ENV}/{HARDWARE_AGENT}.json",
        output:
            pdf=CIRCUIT_OUTPUTS["pdf"],
            png=report(
                CIRCUIT_OUTPUTS["png"],
                caption="../../"
                + CIRCUIT_OUTPUTS["caption"].format(backend=HARDWARE_BACKEND),
                category="Hardware",
            ),
            metrics=CIRCUIT_OUTPUTS["metrics"],
            caption=CIRCUIT_OUTPUTS["caption"],
        log:
            "results/logs/hardware/{backend}/render_circuit.log",
        benchmark:
            "results/benchmarks/hardware/{backend}/render_circuit.tsv"
        localrule: True
        conda:
            "../envs/qspirl.yaml"
        params:
            hardware=hardware_params,
            code=library_code("render_circuit.py"),
        script:
            "../scripts/render_circuit.py"


if NOISY_EVAL:

    rule render_noisy_eval:
        """The noisy evaluation's figure: SR and SPL per condition."""
        input:
            summaries=[NOISY_OUTPUTS["summary"]],
        output:
            pdf=NOISY_FIGURE_OUTPUTS["pdf"],
            png=report(
                NOISY_FIGURE_OUTPUTS["png"],
                caption="../report/noisy_eval_figure.rst",
                category="Hardware",
            ),
        log:
            "results/logs/hardware/{backend}/render_noisy_eval.log",
        benchmark:
            "results/benchmarks/hardware/{backend}/render_noisy_eval.tsv"
        localrule: True
        conda:
            "../envs/qspirl.yaml"
        params:
            agents=[HARDWARE_AGENT],
            code=library_code("render_noisy_eval.py"),
        script:
            "../scripts/render_noisy_eval.py"
