"""Rule render_seed_study: every training seed's test SR and SPL, their mean and 95% interval, under the
headline greedy protocol and the other, the paper's values beside (PDF and PNG)."""

from rule_setup import start

from qspirl.artefacts import read_parquet
from qspirl.evaluation.metrics import other_protocol
from qspirl.report.figures import save_figure
from qspirl.report.paper_results import load_paper_results
from qspirl.report.seed_figure import seed_study_figure

log = start(snakemake)
per_seed = read_parquet(snakemake.input.metrics)
summary = read_parquet(snakemake.input.summary)
protocols = [snakemake.params.protocol, other_protocol(snakemake.params.protocol)]
figure = seed_study_figure(per_seed, summary, protocols, load_paper_results())
save_figure(figure, snakemake.output.pdf, snakemake.output.png)
log.info("%d model x protocol rows over %d env x agent x protocol slots", len(per_seed), len(summary))
