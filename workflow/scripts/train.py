"""Rules train_<bundle> and ablation_train: train the job's runs, each into its run directory (resumes
from the bundle's checkpoint)."""

from rule_setup import start

from qspirl.env.grid import EnvConfig
from qspirl.training.bundles import RunSpec
from qspirl.training.config import TrainConfig
from qspirl.training.trainer import train_bundle

log = start(snakemake, torch_threads=True)
runs = [RunSpec.from_params(run) for run in snakemake.params.runs]
models = train_bundle(
    runs,
    EnvConfig.from_dict(snakemake.params.env_config),
    TrainConfig.from_dict(snakemake.params.train_config),
)
for model in models:
    log.info("wrote %s", model)
