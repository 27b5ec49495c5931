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
from pathlib import Path

import pytest

#: A config with the paper's controller alone (no lane centring): tests that check the
#: parabolic law's hand-worked values on toy corridor frames use it.
PAPER_LAW_YAML = "lane:\n  gain_rad_s_per_m: 0.0\n"


@pytest.fixture
def paper_law(tmp_path: Path) -> Path:
    """A YAML config file: the paper's control law without the lane-centring term."""
    path = tmp_path / "paper_law.yaml"
    path.write_text(PAPER_LAW_YAML)
    return path


def pytest_configure() -> None:
    with contextlib.suppress(ImportError):
        import torch._dynamo  # noqa: F401  (loads triton's LLVM before Mesa's)
