"""Rule paper_claims: the paper's qualitative claims checked one by one against our main table."""

from rule_setup import start

from qspirl.artefacts import provenance, read_parquet, write_atomic, write_parquet
from qspirl.report.paper_comparison import claims_latex, paper_claims

log = start(snakemake)
table = paper_claims(read_parquet(snakemake.input.table))
write_parquet(snakemake.output.table, table, provenance({"inputs": [snakemake.input.table]}))
text = claims_latex(table)
write_atomic(snakemake.output.tex, lambda tmp: tmp.write_text(text))
log.info("%s", table["holds"].value_counts(dropna=False).to_dict())
