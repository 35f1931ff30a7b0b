# Q-SpiRL: regenerate every result of the paper (docs/pipeline.md shows the DAG).
#   snakemake --cores 2                                  the default config (paper's hyperparameters, five seeds)
#   snakemake --cores 2 --configfile config/smoke.yaml   every rule on tiny budgets
#   snakemake --cores 2 --configfile config/seeds_run.yaml   the default, the best single run reported
#   snakemake --profile profiles/slurm --configfile config/search.yaml   the full grid search
# The config is validated before any job runs: the JSON schema (its error names the key first),
# then the cross-field checks.

from snakemake.utils import min_version

from qspirl.pipeline.scheduler import keep_one_timer
from qspirl.pipeline.validation import apply_schema, validate_config

min_version("8.0")
# Snakemake's scheduler arms one more re-planning timer for every job that finishes while others
# wait, and plans ever more often; with this, one at a time (docs/pipeline.md#scheduling).
keep_one_timer()


configfile: "config/config.yaml"


apply_schema(config, "config/schema/config.schema.yaml")
validate_config(config)


include: "workflow/rules/common.smk"


report: "workflow/report/workflow.rst"


include: "workflow/rules/train.smk"
include: "workflow/rules/qtable.smk"
include: "workflow/rules/validate.smk"
include: "workflow/rules/twins.smk"
include: "workflow/rules/select.smk"
include: "workflow/rules/evaluate.smk"
include: "workflow/rules/aggregate.smk"
include: "workflow/rules/render.smk"
include: "workflow/rules/compare.smk"
include: "workflow/rules/ablation.smk"
include: "workflow/rules/hardware.smk"
include: "workflow/rules/hardware_figures.smk"
include: "workflow/rules/report.smk"


# After the rule files, which define what it asks for (default_target makes it the default).
rule all:
    """Every table, figure and report source of the run (and the PDF when a TeX engine is found)."""
    default_target: True
    input:
        final_outputs,
        hardware_outputs,
        report_outputs,
    localrule: True
