"""Rule compare_agents: agent against agent per environment, with intervals and paired tests."""

from rule_setup import start

from qspirl.artefacts import provenance, read_parquet, write_atomic, write_parquet
from qspirl.evaluation.metrics import of_protocol
from qspirl.evaluation.stats import compare_agents
from qspirl.report.paper_comparison import agent_comparison_latex

log = start(snakemake)
keys = [(int(env), agent, int(seed)) for env, agent, seed in snakemake.params.models]
frames = {
    key: of_protocol(read_parquet(path), snakemake.params.protocol)
    for key, path in zip(keys, snakemake.input.episodes, strict=True)
}
statistics = snakemake.params.statistics
table = compare_agents(frames, n_resamples=statistics["n_resamples"], seed=statistics["seed"])
write_parquet(snakemake.output.table, table, provenance({"inputs": list(snakemake.input.episodes), **statistics}))
text = agent_comparison_latex(table)
write_atomic(snakemake.output.tex, lambda tmp: tmp.write_text(text))
log.info("%d rows", len(table))
