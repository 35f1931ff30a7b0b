"""The malloc thresholds: a large block freed stays in the heap instead of going back to the kernel."""

import json
import os
import platform
import subprocess
import sys

import pytest

from qspirl import allocator

pytestmark = pytest.mark.skipif(platform.libc_ver()[0] != "glibc", reason="glibc's malloc only")

#: Allocates and frees 8 MiB with malloc (after raising the thresholds where argv[1] says so) and
#: prints how much of it was mmapped and how much of the heap is free afterwards (glibc's mallinfo2).
PROBE = """
import ctypes, json, sys
from qspirl import allocator
libc = ctypes.CDLL(None)
class Info(ctypes.Structure):
    _fields_ = [(name, ctypes.c_size_t) for name in ("arena", "ordblks", "smblks", "hblks", "hblkhd",
                                                     "usmblks", "fsmblks", "uordblks", "fordblks", "keepcost")]
libc.mallinfo2.restype = Info
libc.malloc.restype, libc.malloc.argtypes, libc.free.argtypes = ctypes.c_void_p, [ctypes.c_size_t], [ctypes.c_void_p]
raised = allocator.keep_freed_memory() if sys.argv[1] == "raise" else False
before = libc.mallinfo2().hblkhd
block = libc.malloc(8 << 20)
mmapped = libc.mallinfo2().hblkhd - before
libc.free(block)
print(json.dumps({"raised": raised, "mmapped": mmapped, "free_in_heap": libc.mallinfo2().fordblks}))
"""


def probe(mode: str, **environ: str) -> dict:
    env = {key: value for key, value in os.environ.items() if key not in allocator.USER_VARIABLES}
    result = subprocess.run([sys.executable, "-c", PROBE, mode], env={**env, **environ}, capture_output=True, text=True)
    assert result.returncode == 0, result.stderr
    return json.loads(result.stdout)


def test_glibc_mmaps_a_large_block_by_default_and_keeps_it_in_the_heap_once_raised():
    assert probe("default")["mmapped"] >= 8 << 20
    raised = probe("raise")
    assert raised["raised"] and raised["mmapped"] == 0 and raised["free_in_heap"] >= 8 << 20


def test_a_users_own_threshold_stands():
    kept = probe("raise", MALLOC_MMAP_THRESHOLD_="131072")
    assert not kept["raised"] and kept["mmapped"] >= 8 << 20
