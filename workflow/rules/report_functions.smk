# The input, params and resources functions of the report rules (report.smk, which includes this file).


def report_files():
    """What the report source always reads (results/paper/): input name → file."""
    return {
        "numbers": rules.numbers.output.tex,
        "main_results": rules.render_main_table.output.tex,
        "seed_summary": rules.seed_summary.output.tex,
        "agent_comparison": rules.compare_agents.output.tex,
        "vs_paper": rules.versus_paper.output.tex,
        "paper_claims": rules.paper_claims.output.tex,
        "trajectories": rules.render_trajectories.output.pdf,
        "fixed_hyperparams": rules.render_fixed_hyperparams.output.tex,
        **{
            f"training_curves_{env}": rules.render_training_curves.output.pdf.format(
                env=env
            )
            for env in ENVS
        },
    }


def report_optional():
    """The report's optional sections: name → the files it reads, there when ``all`` builds them."""
    backend = {"backend": HARDWARE_BACKEND}
    return {
        "hyperparams": [rules.render_hyperparams.output.tex],
        "seeds": [rules.render_seed_study.output.pdf],
        "search": [rules.ranking.output.tex],
        "hardware": [
            EPISODE_OUTPUTS["tex"].format(**backend),
            EPISODE_OUTPUTS["pdf"].format(**backend),
        ],
        "circuit": [
            CIRCUIT_OUTPUTS["pdf"].format(**backend),
            CIRCUIT_OUTPUTS["metrics"].format(**backend),
        ],
        "noisy": [
            NOISY_OUTPUTS["tex"].format(**backend),
            NOISY_FIGURE_OUTPUTS["pdf"].format(**backend),
        ],
        "ledger": [rules.ledger.output.tex],
    }


def report_sections(wildcards):
    """Params: the optional report sections (qspirl.report.latex_document) that ``all`` builds (Plan.report_sections)."""
    return PLAN.report_sections()


def report_inputs(wildcards):
    """Named inputs of the report source: the source, and every file it reads in this run."""
    named = {"source": "workflow/report/reproduction.tex", **report_files()}
    optional = report_optional()
    for section in report_sections(wildcards):
        named |= {Path(path).stem: path for path in optional[section]}
    return named


def number_inputs(wildcards):
    """Named inputs of the report's macros: the tables, and the hardware ones when reported."""
    named = {
        "main": rules.aggregate.output.table,
        "comparison": rules.compare_agents.output.table,
        "versus": rules.versus_paper.output.table,
        "claims": rules.paper_claims.output.table,
    }
    sections = report_sections(wildcards)
    if "hardware" in sections:
        named["hardware"] = EPISODE_OUTPUTS["metrics"].format(backend=HARDWARE_BACKEND)
    if "noisy" in sections:
        named["noisy"] = NOISY_OUTPUTS["summary"].format(backend=HARDWARE_BACKEND)
    if "circuit" in sections:
        named["circuit"] = CIRCUIT_OUTPUTS["metrics"].format(backend=HARDWARE_BACKEND)
    return named


def report_outputs(wildcards):
    """What ``all`` asks of the report: its source and status, and the PDF when a TeX engine was found."""
    outputs = [rules.report_source.output.tex, rules.report_source.output.status]
    return outputs + ([rules.report_pdf.output.pdf] if REPORT_ENGINE else [])
