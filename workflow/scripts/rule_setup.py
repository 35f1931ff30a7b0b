"""The start every rule script shares: log to the rule's log file, pin torch's threads, find qspirl."""

import importlib.util
import logging
import sys
from pathlib import Path

if importlib.util.find_spec("qspirl") is None:  # a conda-deployed job: use the checkout's library
    sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "src"))


def start(snakemake, torch_threads=False):
    """Send logging (and an uncaught error) to ``snakemake.log[0]``; set torch to the rule's threads."""
    logging.basicConfig(
        filename=snakemake.log[0],
        level=logging.INFO,
        format="%(asctime)s %(levelname)s %(name)s: %(message)s",
        force=True,
    )
    logging.captureWarnings(True)
    log = logging.getLogger(snakemake.rule)

    def log_error(kind, value, traceback):
        log.error("%s failed", snakemake.rule, exc_info=(kind, value, traceback))
        sys.__excepthook__(kind, value, traceback)

    sys.excepthook = log_error
    if torch_threads:
        import torch

        torch.set_num_threads(snakemake.threads)
        torch.set_num_interop_threads(snakemake.threads)
    return log
