"""The offscreen backend choice (vinenav.sim.gl) runs in a fresh interpreter: it acts on import."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

CHOOSE = "import os, vinenav.sim.gl as gl; print(gl.BACKEND, os.environ['MUJOCO_GL'])"


def _backend(value: str | None) -> str:
    env = {k: v for k, v in os.environ.items() if k != "MUJOCO_GL"}
    if value is not None:
        env["MUJOCO_GL"] = value
    done = subprocess.run(
        [sys.executable, "-c", CHOOSE], env=env, capture_output=True, text=True, check=True
    )
    return done.stdout.strip()


@pytest.mark.parametrize("value", [None, "", "  "])
def test_unset_or_empty_picks_an_offscreen_backend(value: str | None) -> None:
    backend, exported = _backend(value).split()
    assert backend in ("egl", "osmesa")
    assert exported == backend


def test_a_chosen_backend_is_kept() -> None:
    assert _backend("osmesa") == "osmesa osmesa"
