"""Rule render_training_curves: every agent's selected run, success rate, temperature and return per episode."""

from rule_setup import start

from qspirl.artefacts import read_json, read_parquet
from qspirl.evaluation.selection import winner_file
from qspirl.report.figures import save_figure
from qspirl.report.training_figure import training_figure

log = start(snakemake)
logs = {}
for agent in snakemake.params.agents:
    selection = read_json(getattr(snakemake.input, f"selection_{agent}"))
    logs[agent] = read_parquet(
        winner_file(selection, snakemake.params.runs[agent], getattr(snakemake.input, f"logs_{agent}"))
    )
env = int(snakemake.wildcards.env)
figure = training_figure(logs, snakemake.params.window, env)
save_figure(figure, snakemake.output.pdf, snakemake.output.png)
log.info("curves of %s", {agent: len(frame) for agent, frame in logs.items()})
