"""Evaluating trained agents (paper §IV), above :mod:`qspirl.training`.

- :mod:`.evaluate`: test episodes of a policy under each protocol;
- :mod:`.metrics`: SR, SPL, PL, TR and their summaries;
- :mod:`.selection`: choosing the winning candidate on the validation seeds;
- :mod:`.stats`: intervals and tests across test episodes and training seeds.
"""
