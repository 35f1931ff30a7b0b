"""The grid world of the paper (§III-A), the lowest layer: it imports only the base modules (constants, errors).

- :mod:`.grid`: :class:`~.grid.GridNavEnv` (Gymnasium) and its config :class:`~.grid.EnvConfig`, the reward;
- :mod:`.layout`: the obstacle layouts an episode's seed draws;
- :mod:`.state`: the 29-dimensional one-hot state and its codec;
- :mod:`.frames`: the numpy rasteriser of a frame (``render()``).
"""
