"""Rule twins_<env>_<agent>: write each twin run's files from the run it trains as."""

from rule_setup import start

from qspirl.training.bundles import RunSpec
from qspirl.training.twins import write_twin

log = start(snakemake)
for run in snakemake.params.twins:
    log.info("wrote %s as %s", write_twin(run["source"], RunSpec.from_params(run)), run["source"])
