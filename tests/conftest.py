"""Session-wide test setup.

Mesa's software renderer (llvmpipe, used by MuJoCo with MUJOCO_GL=egl) and Triton (pulled in
by ``torch._dynamo``) each bring their own LLVM; loading Triton's after Mesa's has created a
context crashes the process (segmentation fault in ``triton._C.libtriton``). The suite runs
simulator and torch tests in one process, so Triton is loaded first, whatever order the tests
are selected in. Separate vinenav commands (``vinenav sim``, ``vinenav train``) are separate
processes and never meet this.
"""

from __future__ import annotations

import contextlib


def pytest_configure() -> None:
    with contextlib.suppress(ImportError):
        import torch._dynamo  # noqa: F401  (loads triton's LLVM before Mesa's)
