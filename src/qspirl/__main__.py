"""``python -m qspirl``: the ``qspirl`` command line."""

import sys

from .pipeline.cli import main

sys.exit(main())
