# The reproduction report (qspirl.report.latex_document): workflow/report/reproduction.tex copied beside the
# tables and figures it reads, with its macros (numbers.tex: every number its text quotes) and its
# section switches and training-curve figures (report_sections.tex: hyperparameters, seed study, hardware,
# circuit, noisy evaluation, ledger when built).
# The PDF rule exists only when a TeX engine was found as the DAG was built (REPORT_ENGINE of
# common.smk, config report.engine), and runs where Snakemake runs, where the engine was found;
# otherwise report_status.json says how to compile by hand.


include: "report_functions.smk"


REPORT_PDF = "results/paper/report.pdf"


rule numbers:
    """The report's numbers as LaTeX macros, from the run's tables."""
    input:
        unpack(number_inputs),
    output:
        tex="results/paper/numbers.tex",
    log:
        "results/logs/report/numbers.log",
    benchmark:
        "results/benchmarks/report/numbers.tsv"
    localrule: True
    conda:
        "../envs/qspirl.yaml"
    params:
        run={
            "envs": ENVS,
            "agents": AGENT_NAMES,
            "train_episodes": TRAIN_CONFIG["episodes"],
            "train_seeds": TRAIN_SEEDS,
            "validation_seeds": VALIDATION_SEEDS,
            "test_seeds": TEST_SEEDS,
            "threshold": config["selection"]["threshold"],
            "max_steps": [ENV_CONFIGS[env]["max_steps"] for env in ENVS],
            "trajectory_agent": config["figures"]["trajectory_agent"],
        },
        code=library_code("report_numbers.py"),
    script:
        "../scripts/report_numbers.py"


rule report_source:
    """The reproduction report's LaTeX source beside the files it reads, and its status."""
    input:
        unpack(report_inputs),
    output:
        tex="results/paper/report.tex",
        sections="results/paper/report_sections.tex",
        status="results/paper/report_status.json",
    log:
        "results/logs/report/report_source.log",
    benchmark:
        "results/benchmarks/report/report_source.tsv"
    localrule: True
    conda:
        "../envs/qspirl.yaml"
    params:
        sections=report_sections,
        envs=ENVS,
        engine=REPORT_ENGINE,
        pdf=REPORT_PDF,
        code=library_code("report_source.py"),
    script:
        "../scripts/report_source.py"


if REPORT_ENGINE:

    rule report_pdf:
        """The reproduction report compiled to PDF with the TeX engine found."""
        input:
            tex=rules.report_source.output.tex,
            sections=rules.report_source.output.sections,
        output:
            pdf=report(
                REPORT_PDF,
                caption="../report/report_pdf.rst",
                category="Report",
            ),
        log:
            "results/logs/report/report_pdf.log",
        benchmark:
            "results/benchmarks/report/report_pdf.tsv"
        localrule: True
        conda:
            "../envs/qspirl.yaml"
        params:
            engine=REPORT_ENGINE,
            code=library_code("report_pdf.py"),
        script:
            "../scripts/report_pdf.py"
