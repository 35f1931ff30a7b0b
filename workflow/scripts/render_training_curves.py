"""Rule render_training_curves: every agent's selected run, success rate, temperature and return per episode."""

from rule_setup import start

from qspirl.artefacts import read_json, read_parquet
from qspirl.figures import save_figure
from qspirl.training_figure import training_figure

log = start(snakemake)
logs = {}
for agent in snakemake.params.agents:
    winner = read_json(getattr(snakemake.input, f"selection_{agent}"))["winner"]
    paths = dict(zip(snakemake.params.runs[agent], getattr(snakemake.input, f"logs_{agent}"), strict=False))
    logs[agent] = read_parquet(paths[winner])
env = int(snakemake.wildcards.env)
figure = training_figure(logs, snakemake.params.window, env)
save_figure(figure, snakemake.output.pdf, snakemake.output.png)
log.info("curves of %s", {agent: len(frame) for agent, frame in logs.items()})
