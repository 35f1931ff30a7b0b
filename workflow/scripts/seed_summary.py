"""Rule seed_summary: every selected config's every training seed, and the mean over seeds with its interval."""

from rule_setup import start

from qspirl.artefacts import provenance, read_parquet, write_atomic, write_parquet
from qspirl.evaluation.metrics import of_protocol
from qspirl.evaluation.stats import seed_metrics, seed_summary
from qspirl.report.tables import seed_summary_latex

log = start(snakemake)
keys = [(int(env), agent, int(seed)) for env, agent, seed in snakemake.params.models]
per_seed = seed_metrics(
    {
        key: of_protocol(read_parquet(path), snakemake.params.protocol)
        for key, path in zip(keys, snakemake.input.episodes, strict=True)
    }
)
summary = seed_summary(per_seed)
meta = provenance({"inputs": list(snakemake.input.episodes), "interval": "95% Student t over training seeds"})
write_parquet(snakemake.output.metrics, per_seed, meta)
write_parquet(snakemake.output.summary, summary, meta)
text = seed_summary_latex(summary)
write_atomic(snakemake.output.tex, lambda tmp: tmp.write_text(text))
log.info("%d models, %d env x agent rows", len(per_seed), len(summary))
