"""Rule train: one training run into the output's directory (resumes from its checkpoint.pt)."""

from pathlib import Path

from rule_setup import start

from qspirl.env.grid import EnvConfig
from qspirl.training.config import TrainConfig
from qspirl.training.trainer import train

log = start(snakemake, torch_threads=True)
model = train(
    snakemake.wildcards.agent,
    snakemake.params.hparams,
    EnvConfig.from_dict(snakemake.params.env_config),
    TrainConfig.from_dict(snakemake.params.train_config),
    int(snakemake.wildcards.seed),
    Path(snakemake.output.model).parent,
)
log.info("wrote %s", model)
