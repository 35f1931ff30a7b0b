"""Rule paper_claims: the paper's qualitative claims checked one by one, on the seed means of the
selected configurations (the main table's reported run where the run trained one seed)."""

from rule_setup import start

from qspirl.artefacts import provenance, read_parquet, write_atomic, write_parquet
from qspirl.evaluation.stats import of_seed_protocol
from qspirl.report.paper_comparison import PAPERS_PROTOCOL, claims_latex, paper_claims

log = start(snakemake)
seeds = of_seed_protocol(read_parquet(snakemake.input.seeds), PAPERS_PROTOCOL, "seed summary")
table = paper_claims(read_parquet(snakemake.input.table), seeds)
inputs = [snakemake.input.table, snakemake.input.seeds]
write_parquet(snakemake.output.table, table, provenance({"inputs": inputs, "basis": table["basis"].iloc[0]}))
text = claims_latex(table)
write_atomic(snakemake.output.tex, lambda tmp: tmp.write_text(text))
log.info("judged on %s: %s", table["basis"].iloc[0], table["holds"].value_counts(dropna=False).to_dict())
