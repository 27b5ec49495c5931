"""Frames and message bytes for the ROS tests, built without the code under test.

Frames come from vinenav.synthetic.scenes's ray-cast vineyard lane at 160 x 120 so every
test stays fast. Geometry gives the expected sign: :func:`row_end_side` projects the row's
vanishing point; where it lies right of the image centre (d > 0) the robot must turn right
(angular.z < 0, REP 103), and left where it lies left.

Nothing here imports ROS: the same file serves the ROS 2 (.venv) and ROS 1 (.venv-ros1)
suites.
"""

from __future__ import annotations

import importlib.util
import itertools
import os
import re
import signal
import socket
import subprocess
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from vinenav.core.camera import Intrinsics
from vinenav.synthetic.scenes import RowScene, render, vanishing_column

W, H = 160, 120
INTR = Intrinsics(width=W, height=H, fx=96.8, fy=96.8, cx=80.0, cy=60.0)
#: the RealSense driver's topics (realsense-ros 4.x), the ROS 2 node's defaults in the root
#: namespace
DEPTH = "/camera/camera/aligned_depth_to_color/image_raw"
COLOR = "/camera/camera/color/image_raw"
#: the ROS 1 driver's (realsense2_camera) topics, the ROS 1 node's defaults
DEPTH_ROS1 = "/camera/aligned_depth_to_color/image_raw"
COLOR_ROS1 = "/camera/color/image_raw"
#: the camera_info of the aligned depth stream, by driver (the nodes' defaults)
DEPTH_INFO = "/camera/camera/aligned_depth_to_color/camera_info"
DEPTH_INFO_ROS1 = "/camera/aligned_depth_to_color/camera_info"
#: realsense-ros stamps aligned depth and colour with the colour optical frame
COLOR_FRAME = "camera_color_optical_frame"
#: the node's typed telemetry topics (private: under its name)
TELEMETRY = ("lateral_offset_m", "heading_error_rad", "confidence", "source", "row_end")
#: topics every node has outside its namespace, by ROS convention
GLOBAL_TOPICS = frozenset({"/diagnostics", "/rosout", "/parameter_events", "/clock"})
_ms = itertools.count(1_000_000, 100)  # frame stamps in ms, 100 ms apart, never reused


def next_stamp_ms() -> int:
    """The next frame stamp (ms) of the shared sequence, for a test that sends one stream
    alone or frames as they are (send_pair takes its stamps from the same sequence)."""
    return next(_ms)


@dataclass(frozen=True)
class Raw:
    """The fields of a sensor_msgs/Image, as a driver would fill them."""

    encoding: str
    height: int
    width: int
    step: int
    data: bytes
    is_bigendian: bool = False


def lane(yaw_deg: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """(depth uint16 mm, rgb uint8) looking down a synthetic lane."""
    return render(RowScene(yaw_deg=yaw_deg), INTR, seed=0)


def row_end_side(yaw_deg: float) -> float:
    """+1 if the row end of :func:`lane` lies right of the image centre, -1 if left."""
    side = float(np.sign(vanishing_column(RowScene(yaw_deg=yaw_deg), INTR) - W / 2))
    assert side != 0, "pick a yaw that puts the row end off the centre"
    return side


def wall(mm: int = 500) -> tuple[np.ndarray, np.ndarray]:
    """Something close in front of the camera: an obstacle everywhere."""
    depth = np.full((H, W), mm, dtype=np.uint16)
    return depth, np.full((H, W, 3), 90, dtype=np.uint8)


def depth_raw(depth: np.ndarray, encoding: str = "16UC1", pad: int = 0) -> Raw:
    h, w = depth.shape
    row = depth.astype("<u2").tobytes()
    if pad:
        rows = [row[i * w * 2 : (i + 1) * w * 2] + b"\x00" * pad for i in range(h)]
        row = b"".join(rows)
    return Raw(encoding, h, w, w * 2 + pad, row)


def rgb_raw(rgb: np.ndarray, encoding: str = "rgb8") -> Raw:
    h, w = rgb.shape[:2]
    pixels = rgb[..., ::-1] if encoding == "bgr8" else rgb
    return Raw(encoding, h, w, w * 3, np.ascontiguousarray(pixels).tobytes())


def live(color: Raw, ms: int) -> Raw:
    """``color`` as a live camera sends it: its pixel noise makes no two frames equal. The
    node stops on a camera that re-sends one picture (planner.max_frozen_s), and these tests
    re-send frames on purpose. Here every byte's lowest three bits are XORed with the pair's
    number modulo 8, so pairs up to 7 apart (a fault pair between good ones too) differ."""
    data = (np.frombuffer(color.data, np.uint8) ^ np.uint8((ms // 100) % 8)).tobytes()
    return Raw(color.encoding, color.height, color.width, color.step, data, color.is_bigendian)


def free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def lane_pair(yaw: float, encoding: str = "rgb8") -> tuple[Raw, Raw]:
    depth, rgb = lane(yaw)
    return depth_raw(depth), rgb_raw(rgb, encoding)


def _bad_depth_encoding(d: Raw, c: Raw) -> tuple[Raw, Raw]:
    return Raw("8UC1", d.height, d.width, d.width, d.data[: d.width * d.height]), c


def _bad_colour_encoding(d: Raw, c: Raw) -> tuple[Raw, Raw]:
    return d, Raw("mono8", c.height, c.width, c.width, c.data[: c.width * c.height])


def _bad_step(d: Raw, c: Raw) -> tuple[Raw, Raw]:
    return Raw(d.encoding, d.height, d.width, d.width, d.data), c


def _bad_size(d: Raw, c: Raw) -> tuple[Raw, Raw]:
    return d, Raw(c.encoding, c.height, c.width, c.step, c.data[: -c.step])


def _sizes_differ(d: Raw, c: Raw) -> tuple[Raw, Raw]:
    return d, rgb_raw(np.zeros((H // 2, W // 2, 3), np.uint8))


#: fault -> (frames -> broken frames, the reason the node must give)
FAULTS = {
    "depth encoding": (_bad_depth_encoding, r"depth image: encoding '8UC1' is not supported"),
    "colour encoding": (_bad_colour_encoding, r"colour image: encoding 'mono8' is not supported"),
    "step": (_bad_step, rf"depth image: step {W} is less than width {W} x 2 bytes = {2 * W}"),
    "size": (_bad_size, rf"colour image: {W * 3 * (H - 1)} bytes of data, expected step"),
    "sizes differ": (
        _sizes_differ,
        rf"bad frame: RGB frame \({H // 2} x {W // 2}\) and depth frame \({H} x {W}\) differ",
    ),
}


def tiny_model(folder: Path) -> Path:
    """A real 16 x 16 ONNX classifier with its sidecar, small enough to reason about:
    logits = 10 x the mean of each normalised channel, so a red frame is "left", a green one
    "center" and a blue one "right" (with ImageNet statistics, about 22 vs -20 logits)."""
    import onnx
    from onnx import TensorProto, helper

    from vinenav.cnn.sidecar import write_sidecar

    scale = helper.make_tensor("scale", TensorProto.FLOAT, [1], [10.0])
    graph = helper.make_graph(
        [
            helper.make_node("GlobalAveragePool", ["input"], ["pooled"]),
            helper.make_node("Flatten", ["pooled"], ["flat"], axis=1),
            helper.make_node("Mul", ["flat", "scale"], ["logits"]),
        ],
        "tiny",
        [helper.make_tensor_value_info("input", TensorProto.FLOAT, [1, 3, 16, 16])],
        [helper.make_tensor_value_info("logits", TensorProto.FLOAT, [1, 3])],
        initializer=[scale],
    )
    model = helper.make_model(graph, opset_imports=[helper.make_opsetid("", 13)])
    model.ir_version = 8
    path = folder / "tiny.onnx"
    onnx.save(model, str(path))
    write_sidecar(
        path,
        {
            "labels": ["left", "center", "right"],
            "input_size": [16, 16],
            "mean": [0.485, 0.456, 0.406],
            "std": [0.229, 0.224, 0.225],
            "output": "logits",
            "arch": "tiny-test-graph",
        },
    )
    return path


def solid(rgb: tuple[int, int, int]) -> tuple[Raw, Raw]:
    """No valid depth (the depth layer gives up) and a colour frame of one colour."""
    depth = np.zeros((H, W), np.uint16)
    colour = np.empty((H, W, 3), np.uint8)
    colour[:] = rgb
    return depth_raw(depth), rgb_raw(colour)


def start_process(cmd: list[str], log_path: Path) -> subprocess.Popen[bytes]:
    out = open(log_path, "wb")  # noqa: SIM115 - lives as long as the process
    return subprocess.Popen(cmd, stdout=out, stderr=subprocess.STDOUT, env=os.environ.copy())


def stop_process(proc: subprocess.Popen[bytes], sig: int = signal.SIGTERM) -> int:
    if proc.poll() is None:
        proc.send_signal(sig)
    try:
        return proc.wait(timeout=15)
    except subprocess.TimeoutExpired:
        proc.kill()
        return proc.wait()


class DriverBase:
    """What the node contract needs of a middleware, written once: a subclass publishes
    (:meth:`send`), waits (:meth:`spin_until`) and reads a command's stamp (:meth:`cmd_stamp`);
    its subscriptions fill ``states``, ``cmds``, ``logs`` (rosout) and ``diags``."""

    #: log level name -> the middleware's rosout level
    levels: dict[str, int]
    #: the node's logger name on rosout
    log_name: str
    #: the node's fully qualified name (``/ns/name``)
    fqn: str

    def __init__(self) -> None:
        self.cmds: list[Any] = []
        self.states: list[dict[str, Any]] = []
        self.logs: list[Any] = []
        self.diags: list[Any] = []
        self.debug: list[Any] = []
        #: telemetry topic -> the values received (``msg.data``)
        self.telemetry: dict[str, list[Any]] = {t: [] for t in TELEMETRY}
        #: ~/block_state (JSON), with ros.block_follow
        self.block: list[dict[str, Any]] = []

    def spin_until(self, pred: Callable[[], bool], timeout: float = 8.0) -> bool:
        raise NotImplementedError

    def send(self, stream: str, raw: Raw, ms: int, frame_id: str = COLOR_FRAME) -> None:
        raise NotImplementedError

    def send_camera_info(
        self, width: int, height: int, k: tuple[float, ...], frame_id: str = COLOR_FRAME
    ) -> None:
        """A sensor_msgs/CameraInfo on the depth stream's camera_info topic."""
        raise NotImplementedError

    def set_enabled(self, on: bool) -> str:
        """Through the node's ``~/enable`` service (std_srvs/SetBool): its answer's message."""
        raise NotImplementedError

    def send_odometry(self, x_m: float, y_m: float, yaw_rad: float) -> None:
        """A nav_msgs/Odometry pose on ``odom`` (the node's default, in its namespace)."""
        raise NotImplementedError

    @staticmethod
    def cmd_stamp(cmd: Any) -> tuple[int, int]:
        raise NotImplementedError

    def send_pair(
        self, depth: Raw, color: Raw, depth_frame: str = COLOR_FRAME, color_frame: str = COLOR_FRAME
    ) -> int:
        ms = next(_ms)
        self.send("depth", depth, ms, depth_frame)
        self.send("color", live(color, ms), ms, color_frame)
        return ms

    def _state(self, ms: int) -> dict[str, Any] | None:
        return next(
            (
                s
                for s in list(self.states)
                if s["stamp"] is not None and abs(s["stamp"] - ms / 1000) < 1e-6
            ),
            None,
        )

    def answered(self, ms: int, timeout: float) -> bool:
        return self.spin_until(lambda: self._state(ms) is not None, timeout)

    def state_for(self, ms: int) -> dict[str, Any]:
        assert self.answered(ms, 8.0), f"no state for stamp {ms} ms"
        found = self._state(ms)
        assert found is not None
        return found

    def cmd_for(self, ms: int) -> Any:
        key = (ms // 1000, (ms % 1000) * 1_000_000)

        def find() -> Any:
            return next((c for c in list(self.cmds) if self.cmd_stamp(c) == key), None)

        assert self.spin_until(lambda: find() is not None, 5.0), f"no command for {ms} ms"
        return find()

    def logged(self, pattern: str, level: str | None = None, since: int = 0) -> bool:
        """Whether the node logged a line matching ``pattern`` (at ``level``: "info", "warn"...)
        among its rosout messages from number ``since`` on."""
        rx, want = re.compile(pattern), None if level is None else self.levels[level]
        return self.spin_until(
            lambda: any(
                m.name == self.log_name and rx.search(m.msg) and want in (None, m.level)
                for m in list(self.logs)[since:]
            ),
            5.0,
        )

    def planner_status(self, since: int = 0) -> Any:
        """The newest "<node>: planner" diagnostics status among those from number ``since`` on."""
        for arr in reversed(list(self.diags)[since:]):
            for st in arr.status:
                if st.name == f"{self.fqn.lstrip('/')}: planner":
                    return st
        return None

    def wait_answering(self) -> None:
        # Connected both ways only once a frame gets its answer: send until then.
        for _ in range(30):
            if self.answered(self.send_pair(*lane_pair(0.0)), 1.0):
                return
        raise AssertionError("the node never answered a frame")


ROOT = Path(__file__).resolve().parents[2]

#: Reads a recording with vinenav's own bag reader and keeps its frames as arrays
#: (argv: the bag, the .npz to write).
_EXPORT = """
import sys
import numpy as np
from vinenav.io.bags.reader import BagFrames
frames = [f for f in BagFrames(sys.argv[1]) if f.ok]
i = frames[0].intrinsics
np.savez_compressed(
    sys.argv[2],
    stamps=np.array([f.stamp_s for f in frames]),
    depth=np.stack([f.depth for f in frames]),
    rgb=np.stack([f.rgb for f in frames]),
    camera=np.array([i.width, i.height, i.fx, i.fy, i.cx, i.cy]),
)
"""


@dataclass(frozen=True)
class SimRow:
    """The frames of one simulated row, as recorded: depth (mm), colour and the camera."""

    stamps: np.ndarray
    depth: np.ndarray
    rgb: np.ndarray
    camera: tuple[int, int, tuple[float, ...]]  # width, height, K (row-major)


def _sim_python() -> str:
    """An interpreter with MuJoCo and rosbags: this one, else the main environment's (the ROS 1
    suite's .venv-ros1 has neither)."""
    if importlib.util.find_spec("mujoco") and importlib.util.find_spec("rosbags"):
        return sys.executable
    return str(ROOT / ".venv" / "bin" / "python")


def recorded_sim_row(folder: Path, seed: int = 0) -> SimRow:
    """One row of the default vineyard driven in closed loop by ``vinenav run --source sim``,
    recorded with ``--record`` (an MCAP bag) and read back with vinenav's bag reader. The
    simulator ends the episode at the row end by ground truth."""
    bag, frames = folder / "sim_row.mcap", folder / "sim_row.npz"
    env = {**os.environ, "MUJOCO_GL": os.environ.get("MUJOCO_GL", "egl")}
    run = [_sim_python(), "-m", "vinenav", "run", "--source", "sim", "--model", "none"]
    run += ["--image-scale", "0.25", "--seed", str(seed), "--record", str(bag)]
    run += ["--csv", str(folder / "sim_row.csv")]
    subprocess.run(run, check=True, capture_output=True, env=env, timeout=600)
    subprocess.run(
        [_sim_python(), "-c", _EXPORT, str(bag), str(frames)],
        check=True,
        capture_output=True,
        env=env,
        timeout=300,
    )
    with np.load(frames) as data:
        w, h, fx, fy, cx, cy = (float(v) for v in data["camera"])
        k = (fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0)
        return SimRow(data["stamps"], data["depth"], data["rgb"], (int(w), int(h), k))
