"""Rule select: the run an env × agent reports, by the selection rule (paper §III-C) on its validation episodes
(or, with ``selection.split: test``, its test episodes), under the configured greedy protocol."""

from rule_setup import start

from qspirl.artefacts import provenance, read_parquet, write_json
from qspirl.evaluation.metrics import of_protocol
from qspirl.evaluation.selection import select_run

log = start(snakemake)
runs = [(config, int(seed)) for config, seed in snakemake.params.runs]
protocol, split = snakemake.params.protocol, snakemake.params.split
episodes = {
    run: of_protocol(read_parquet(path), protocol) for run, path in zip(runs, snakemake.input.episodes, strict=True)
}
env, agent = int(snakemake.wildcards.env), snakemake.wildcards.agent
record = select_run(env, agent, episodes, snakemake.params.hparams, snakemake.params.threshold, snakemake.params.unit)
record |= {"protocol": protocol, "split": split}
write_json(snakemake.output.selection, {**record, "provenance": provenance({"env": env, "agent": agent})})
log.info("selected %s (met threshold: %s)", record["winner"], record["met_threshold"])
