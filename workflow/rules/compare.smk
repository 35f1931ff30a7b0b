# Comparisons, each one table written as Parquet and as LaTeX by one rule: agent against agent on
# the shared test seeds and training seeds (qspirl.evaluation.stats.compare_agents), and our main table against
# the paper's, number by number and claim by claim (qspirl.report.paper_comparison).


rule compare_agents:
    """Agent against agent on the shared test seeds and training seeds, in data and LaTeX."""
    input:
        episodes=seed_episode_files(),
    output:
        table="results/tables/agent_comparison.parquet",
        tex=report(
            "results/paper/agent_comparison.tex",
            caption="../report/agent_comparison.rst",
            category="Tables",
        ),
    log:
        "results/logs/compare/agent_comparison.log",
    benchmark:
        "results/benchmarks/compare/agent_comparison.tsv"
    localrule: True
    conda:
        "../envs/qspirl.yaml"
    params:
        models=seed_keys(),
        protocol=PROTOCOL,
        statistics=config["statistics"],
        code=library_code("compare_agents.py"),
    script:
        "../scripts/compare_agents.py"


rule versus_paper:
    """Our main table against the paper's, number by number."""
    input:
        table=rules.aggregate.output.table,
    output:
        table="results/tables/vs_paper.parquet",
        tex=report(
            "results/paper/vs_paper.tex",
            caption="../report/vs_paper.rst",
            category="Tables",
        ),
    log:
        "results/logs/compare/vs_paper.log",
    benchmark:
        "results/benchmarks/compare/vs_paper.tsv"
    localrule: True
    conda:
        "../envs/qspirl.yaml"
    params:
        code=library_code("versus_paper.py"),
    script:
        "../scripts/versus_paper.py"


rule paper_claims:
    """The paper's claims checked claim by claim, on the seed means (one seed: the main table)."""
    input:
        table=rules.aggregate.output.table,
        seeds=rules.seed_summary.output.summary,
    output:
        table="results/tables/paper_claims.parquet",
        tex=report(
            "results/paper/paper_claims.tex",
            caption="../report/paper_claims.rst",
            category="Tables",
        ),
    log:
        "results/logs/compare/paper_claims.log",
    benchmark:
        "results/benchmarks/compare/paper_claims.tsv"
    localrule: True
    conda:
        "../envs/qspirl.yaml"
    params:
        code=library_code("paper_claims.py"),
    script:
        "../scripts/paper_claims.py"
