# The main results as data: SR, SPL, PL, TR (mean ± SE) per env × agent, with the selected config.


rule aggregate:
    input:
        episodes=per_pair("results/eval/{env}/{agent}.parquet"),
        selections=per_pair("results/selected/{env}/{agent}.json"),
    output:
        table="results/tables/main_results.parquet",
    log:
        "results/logs/aggregate/main_results.log",
    benchmark:
        "results/benchmarks/aggregate/main_results.tsv"
    conda:
        "../envs/qspirl.yaml"
    params:
        pairs=pairs(),
    script:
        "../scripts/aggregate.py"
