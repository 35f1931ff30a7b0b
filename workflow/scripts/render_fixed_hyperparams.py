"""Rule render_fixed_hyperparams: the paper's fixed-hyperparameter table (its Table III) from the config, as LaTeX."""

from rule_setup import start

from qspirl.artefacts import write_atomic
from qspirl.env.grid import EnvConfig
from qspirl.report.hparams_table import fixed_hyperparams_latex, fixed_rows
from qspirl.training.config import TrainConfig

log = start(snakemake)
params = snakemake.params
env_configs = [EnvConfig.from_dict(values) for values in params.env_configs]
rows = fixed_rows(TrainConfig.from_dict(params.train), env_configs, params.hparams)
text = fixed_hyperparams_latex(rows)
write_atomic(snakemake.output.tex, lambda tmp: tmp.write_text(text))
log.info("wrote %s; differing from the paper: %s", snakemake.output.tex, [row.label for row in rows if row.differs])
