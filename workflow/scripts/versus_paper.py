"""Rule versus_paper: our main table beside the paper's, number by number, with a verdict per row."""

from rule_setup import start

from qspirl.artefacts import provenance, read_parquet, write_atomic, write_parquet
from qspirl.report.paper_comparison import versus_paper, versus_paper_latex
from qspirl.report.paper_results import PAPER_SOURCE

log = start(snakemake)
table = versus_paper(read_parquet(snakemake.input.table))
write_parquet(snakemake.output.table, table, provenance({"inputs": [snakemake.input.table], "paper": PAPER_SOURCE}))
text = versus_paper_latex(table)
write_atomic(snakemake.output.tex, lambda tmp: tmp.write_text(text))
log.info("%s", table["verdict"].value_counts().to_dict())
