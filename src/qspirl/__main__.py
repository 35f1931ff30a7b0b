"""``python -m qspirl``: the ``qspirl`` command line."""

import sys

from .cli import main

sys.exit(main())
