"""The public face: every package's ``__all__`` resolves, lazily, to the defining object."""

from __future__ import annotations

import importlib
import subprocess
import sys

import pytest

import vinenav

PACKAGES = (
    "vinenav",
    "vinenav.core",
    "vinenav.cnn",
    "vinenav.io",
    "vinenav.sim",
    "vinenav.ros",
    "vinenav.datasets",
    "vinenav.synthetic",
    "vinenav.viz",
    "vinenav.training",
    "vinenav.experiments",
)


@pytest.mark.parametrize("package", PACKAGES)
def test_every_public_name_resolves(package: str) -> None:
    module = importlib.import_module(package)
    assert len(set(module.__all__)) == len(module.__all__)
    for name in module.__all__:
        value = getattr(module, name)
        assert value is not None, f"{package}.{name}"
        assert name in dir(module)


def test_the_top_level_names_are_the_core_objects() -> None:
    from vinenav.core.planner import Planner
    from vinenav.core.settings import VinenavConfig
    from vinenav.core.types import Command
    from vinenav.errors import VinenavError

    assert (vinenav.Planner, vinenav.Command, vinenav.VinenavConfig) == (
        Planner,
        Command,
        VinenavConfig,
    )
    assert vinenav.VinenavError is VinenavError
    assert vinenav.__version__ == "0.1.0"


def test_an_unknown_name_is_an_attribute_error() -> None:
    with pytest.raises(AttributeError, match=r"module 'vinenav.core' has no attribute 'Planer'"):
        vinenav.core.Planer  # noqa: B018


def test_importing_the_packages_loads_no_heavy_dependency() -> None:
    heavy = ("torch", "timm", "mujoco", "rclpy", "rospy", "onnxruntime", "rosbags", "pyrealsense2")
    code = (
        "import sys\n"
        f"for name in {PACKAGES!r}: __import__(name)\n"
        f"print(','.join(m for m in {heavy!r} if m in sys.modules))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""
