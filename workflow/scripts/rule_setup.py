"""The start every rule script shares: find qspirl, pin the numerics, log to the rule's log file.

Snakemake's script preamble imports neither numpy nor torch, and every script imports this module
first, so the numeric pins (docs/reproducibility.md) are in force before either is imported.
"""

import importlib.util
import logging
import sys
from pathlib import Path

if importlib.util.find_spec("qspirl") is None:  # a conda-deployed job: use the checkout's library
    sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "src"))

from qspirl import numerics  # noqa: E402  (importing qspirl applies the pins)


def start(snakemake, torch_threads=False):
    """Send logging (and an uncaught error) to ``snakemake.log[0]``; set torch's threads (pinned: one)."""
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

        numerics.pin_threads(snakemake.threads)
        torch.set_num_interop_threads(snakemake.threads)
    log.info("numerics: %s", numerics.report())
    return log
