"""Rule twins_<env>_<agent>: write each twin run's files, Q-table and validation from the run it trains as."""

from rule_setup import start

from qspirl.training.bundles import RunSpec
from qspirl.training.twins import write_twin, write_twin_episodes, write_twin_table

log = start(snakemake)
for run in snakemake.params.twins:
    source, twin = run["source"], RunSpec.from_params(run)
    write_twin(source, twin)
    write_twin_table(source, twin.out_dir)
    write_twin_episodes(source, twin.out_dir)
    log.info("wrote %s as %s", twin.out_dir, source)
