"""Rule ledger: every flipped switch against the default runs, as Parquet and LaTeX (qspirl.pipeline.ledger)."""

from rule_setup import start

from qspirl.artefacts import provenance, read_parquet, write_atomic, write_parquet
from qspirl.pipeline.ledger import ledger_latex, ledger_table
from qspirl.pipeline.variants import parse_variants

log = start(snakemake)
config = snakemake.config
test = {
    tuple(key): read_parquet(path)
    for key, path in zip(snakemake.params.files["test"], snakemake.input.test, strict=True)
}
validation = {
    tuple(key): read_parquet(path)
    for key, path in zip(snakemake.params.files["validation"], snakemake.input.validation, strict=True)
}
table = ledger_table(config, parse_variants(config), test, validation)
write_parquet(snakemake.output.table, table, provenance({"ablation": config["ablation"], "envs": config["envs"]}))
write_atomic(snakemake.output.tex, lambda tmp: tmp.write_text(ledger_latex(table)))
log.info("%d ledger rows", len(table))
