# The main results as data: SR, SPL, PL, TR (mean ± SE) per env × agent, with the selected config,
# and across training seeds: every seed's metrics and their mean with a 95% t-interval.


include: "aggregate_functions.smk"


rule seed_summary:
    """Every training seed's test metrics and their mean with a 95% t-interval."""
    input:
        episodes=seed_episode_files(),
    output:
        metrics="results/tables/seed_metrics.parquet",
        summary="results/tables/seed_summary.parquet",
        tex=report(
            "results/paper/seed_summary.tex",
            caption="../report/seed_summary.rst",
            category="Tables",
        ),
    log:
        "results/logs/aggregate/seed_summary.log",
    benchmark:
        "results/benchmarks/aggregate/seed_summary.tsv"
    localrule: True
    conda:
        "../envs/qspirl.yaml"
    params:
        models=seed_keys(),
        protocol=PROTOCOL,
        code=library_code("seed_summary.py"),
    script:
        "../scripts/seed_summary.py"


rule aggregate:
    """The main results as data: SR, SPL, PL, TR (mean ± SE) per env × agent, with the selected config."""
    input:
        episodes=per_pair(rules.evaluate.output.episodes),
        selections=per_pair(rules.select.output.selection),
        seeds=rules.seed_summary.output.summary,
    output:
        table="results/tables/main_results.parquet",
    log:
        "results/logs/aggregate/main_results.log",
    benchmark:
        "results/benchmarks/aggregate/main_results.tsv"
    localrule: True
    conda:
        "../envs/qspirl.yaml"
    params:
        pairs=pairs(),
        protocol=PROTOCOL,
        code=library_code("aggregate.py"),
    script:
        "../scripts/aggregate.py"
