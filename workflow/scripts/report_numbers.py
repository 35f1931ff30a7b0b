"""Rule numbers: every number the report's text quotes, as LaTeX macros (results/paper/numbers.tex)."""

from rule_setup import start

from qspirl.artefacts import parquet_meta, read_json, read_parquet, write_atomic
from qspirl.report.macros import report_numbers

log = start(snakemake)
inputs = snakemake.input
hardware = read_json(inputs.hardware) if "hardware" in inputs.keys() else None
noisy = read_parquet(inputs.noisy) if "noisy" in inputs.keys() else None
circuit = read_json(inputs.circuit) if "circuit" in inputs.keys() else None
tables = [read_parquet(path) for path in (inputs.main, inputs.comparison, inputs.versus, inputs.claims)]
commit = parquet_meta(inputs.main).get("git_commit")
text = report_numbers(snakemake.params.run, *tables, hardware=hardware, noisy=noisy, commit=commit, circuit=circuit)
write_atomic(snakemake.output.tex, lambda tmp: tmp.write_text(text))
log.info("%d macros", text.count("\\newcommand"))
