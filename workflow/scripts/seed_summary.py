"""Rule seed_summary: every selected config's every training seed under each greedy protocol, and the mean
over seeds with its interval; the LaTeX table is the headline protocol's, with the other's SR and SPL."""

from rule_setup import start

from qspirl.artefacts import provenance, read_parquet, write_atomic, write_parquet
from qspirl.evaluation.metrics import other_protocol
from qspirl.evaluation.stats import of_seed_protocol, seed_metrics, seed_summary
from qspirl.report.tables import seed_summary_latex

log = start(snakemake)
keys = [(int(env), agent, int(seed)) for env, agent, seed in snakemake.params.models]
per_seed = seed_metrics({key: read_parquet(path) for key, path in zip(keys, snakemake.input.episodes, strict=True)})
summary = seed_summary(per_seed)
meta = provenance({"inputs": list(snakemake.input.episodes), "interval": "95% Student t over training seeds"})
write_parquet(snakemake.output.metrics, per_seed, meta)
write_parquet(snakemake.output.summary, summary, meta)
protocol = snakemake.params.protocol
other = other_protocol(protocol)
text = seed_summary_latex(
    of_seed_protocol(summary, protocol, "seed summary"), protocol, of_seed_protocol(summary, other, "seed summary")
)
write_atomic(snakemake.output.tex, lambda tmp: tmp.write_text(text))
log.info("%d models, %d env x agent x protocol rows", len(keys), len(summary))
