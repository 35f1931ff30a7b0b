"""Rule render_main_table: the main results table as LaTeX."""

from rule_setup import start

from qspirl.artefacts import read_parquet, write_atomic
from qspirl.report.tables import main_results_latex

log = start(snakemake)
text = main_results_latex(read_parquet(snakemake.input.table), snakemake.params.threshold)
write_atomic(snakemake.output.tex, lambda tmp: tmp.write_text(text))
log.info("wrote %s", snakemake.output.tex)
