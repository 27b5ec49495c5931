"""The planner at run time imports neither torch nor ROS nor onnxruntime nor MuJoCo."""

from __future__ import annotations

import subprocess
import sys

HEAVY = ("torch", "rclpy", "rospy", "onnxruntime", "mujoco", "tensorflow", "timm")
MODULES = (
    "vinenav",
    "vinenav.core",
    "vinenav.core.planner",
    "vinenav.core.detector",
    "vinenav.core.control",
    "vinenav.core.obstacle",
    "vinenav.core.shaping",
    "vinenav.viz.overlay",
    "vinenav.synthetic.scenes",
    "vinenav.bench",
    "vinenav.bench.depth",
    "vinenav.bench.runner",
    "vinenav.bench.timing",
    "vinenav.cli.window",
    "vinenav.cli.config_cmd",
    "vinenav.cli.bench",
    "vinenav.cli.samples",
    "vinenav.cli.experiment",
)


def test_core_imports_stay_light() -> None:
    code = (
        "import sys\n"
        f"for name in {MODULES!r}: __import__(name)\n"
        f"print(','.join(m for m in {HEAVY!r} if m in sys.modules))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == ""
