"""What the native-kernel tests share: whether a C compiler is there (on CI one must be)."""

from __future__ import annotations

import os

import pytest

from qspirl.agents import native
from qspirl.agents.native import KernelBuildError


def have_compiler() -> bool:
    """Whether a C compiler is found."""
    try:
        native.compiler()
    except KernelBuildError:
        return False
    return True


#: Skips a test without a C compiler, except on CI, where .ci/run installs one.
needs_compiler = pytest.mark.skipif(not have_compiler() and not os.environ.get("CI"), reason="no C compiler")
