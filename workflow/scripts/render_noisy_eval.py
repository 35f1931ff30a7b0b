"""Rule render_noisy_eval: SR and SPL exact, with shot noise and with device noise, and the changed actions."""

from rule_setup import start

from qspirl.artefacts import read_parquet
from qspirl.hardware.noisy_figure import noisy_eval_figure
from qspirl.report.figures import save_figure

log = start(snakemake)
summaries = {
    agent: read_parquet(path) for agent, path in zip(snakemake.params.agents, snakemake.input.summaries, strict=True)
}
figure = noisy_eval_figure(summaries, snakemake.wildcards.backend)
save_figure(figure, snakemake.output.pdf, snakemake.output.png)
log.info("conditions of %s", {agent: list(frame["condition"]) for agent, frame in summaries.items()})
