"""Rule render_hyperparams: search space and selected values as LaTeX."""

from rule_setup import start

from qspirl.artefacts import read_json, write_atomic
from qspirl.report.tables import hyperparams_latex

log = start(snakemake)
keys = [(int(env), agent) for env, agent in snakemake.params.pairs]
selections = {key: read_json(path) for key, path in zip(keys, snakemake.input.selections, strict=True)}
params = snakemake.params
text = hyperparams_latex(params.envs, params.search, selections, params.threshold)
write_atomic(snakemake.output.tex, lambda tmp: tmp.write_text(text))
log.info("wrote %s", snakemake.output.tex)
