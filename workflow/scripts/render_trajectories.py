"""Rule render_trajectories: one agent's test trajectory in every environment (PDF and PNG)."""

from rule_setup import start

from qspirl.artefacts import read_parquet
from qspirl.env.grid import EnvConfig
from qspirl.evaluation.metrics import of_protocol
from qspirl.report.figures import pick_episode, save_figure, trajectories_figure

log = start(snakemake)
panels = [
    (EnvConfig.from_dict(env_config), pick_episode(of_protocol(read_parquet(path), snakemake.params.protocol)))
    for env_config, path in zip(snakemake.params.env_configs, snakemake.input.episodes, strict=True)
]
save_figure(trajectories_figure(panels, snakemake.params.agent), snakemake.output.pdf, snakemake.output.png)
log.info("seeds shown: %s", [int(episode["seed"]) for _, episode in panels])
