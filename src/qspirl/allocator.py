"""Freed memory kept in the process: glibc's malloc tuned so that a training loop's large tensors do not
fault in fresh pages on every allocation.

glibc serves a block above its mmap threshold with a fresh ``mmap`` and returns it to the kernel on
``free``, and trims the heap's free top beyond its trim threshold; its threshold adapts upwards only
on some of those frees. A training step allocates and frees the same activations (K × T × B × neurons
floats: 7 MB for a bundle of 16 spiking runs at T = 30) thousands of times, so every first touch
of such a block can page-fault zeroed memory back in: a spiking layer's forward kernel measured 4-8×
slower with its output freshly allocated than on reused memory. Raising both thresholds keeps freed
blocks in the heap for the next step. The arithmetic is untouched: torch aligns every tensor to
64 bytes wherever its memory comes from (docs/training.md, "Memory").
"""

from __future__ import annotations

import ctypes
import functools
import logging
import os
import platform

log = logging.getLogger(__name__)

#: mallopt's parameter numbers (glibc's malloc.h).
M_TRIM_THRESHOLD = -1
M_MMAP_THRESHOLD = -3
#: Blocks below this come from the heap: glibc's largest mmap threshold on 64-bit systems.
MMAP_THRESHOLD = 32 * 1024 * 1024
#: Free memory at the heap's top beyond this goes back to the kernel.
TRIM_THRESHOLD = 1024 * 1024 * 1024
#: glibc's own environment variables for the two thresholds: where a user set one, it stands.
USER_VARIABLES = ("MALLOC_MMAP_THRESHOLD_", "MALLOC_TRIM_THRESHOLD_")


@functools.cache
def keep_freed_memory() -> bool:
    """Raise this process's malloc thresholds (once) where it runs on glibc and the user set neither;
    whether they are raised."""
    if platform.system() != "Linux" or platform.libc_ver()[0] != "glibc":
        return False
    if any(name in os.environ for name in USER_VARIABLES):
        log.info("malloc thresholds left as set in %s", ", ".join(n for n in USER_VARIABLES if n in os.environ))
        return False
    mallopt = ctypes.CDLL(None).mallopt
    mallopt.argtypes, mallopt.restype = [ctypes.c_int, ctypes.c_int], ctypes.c_int
    raised = mallopt(M_MMAP_THRESHOLD, MMAP_THRESHOLD) == 1 and mallopt(M_TRIM_THRESHOLD, TRIM_THRESHOLD) == 1
    if not raised:
        log.warning("glibc refused the malloc thresholds: large tensors fault in fresh pages (slower, same numbers)")
    return raised
