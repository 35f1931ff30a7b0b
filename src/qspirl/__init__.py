"""qspirl: the library of the Q-SpiRL reproduction (see README).

Importing it registers the grid world with Gymnasium as :data:`ENV_ID`, so that
``gymnasium.make("qspirl/GridNav-v0", size=30, render_mode="rgb_array")`` builds it (or, without
importing qspirl first, ``gymnasium.make("qspirl:qspirl/GridNav-v0", ...)``). The registration
names its entry point as a string, so this import stays light: neither torch nor matplotlib.

Importing it first applies the numeric pins (:mod:`qspirl.numerics`) to the process's environment,
before Gymnasium brings in numpy, so that torch and numpy start on the pinned code paths;
``QSPIRL_NATIVE_NUMERICS=1`` opts out (docs/reproducibility.md).
"""

from . import numerics

numerics.pin()

import gymnasium  # noqa: E402  (after the pins: numpy reads them when it is first imported)

__version__ = "0.1.0"

#: Gymnasium id of :class:`qspirl.env.grid.GridNavEnv`; the constants of ``EnvConfig`` are ``make`` kwargs.
ENV_ID = "qspirl/GridNav-v0"

gymnasium.register(id=ENV_ID, entry_point="qspirl.env.grid:GridNavEnv")
