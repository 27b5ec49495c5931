"""Benchmark a node through the middleware: frames in at a fixed rate, commands out.

    vinenav bench middleware --middleware ros2 --out runs/ros/bench_ros2.json
    .venv-ros1/bin/python -m vinenav bench middleware --middleware ros1 --out bench_ros1.json

Starts the node as its own process (ROS 1: and a private rosmaster on 127.0.0.1), publishes
synthetic 640 x 480 depth + colour pairs, and measures, per pair, the time from publishing
the second frame to receiving the node's state message. ROS 2 refuses to run unless
ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST (run it inside ``unshare -n`` as the tests do).
"""

from __future__ import annotations

import json
import os
import platform
import signal
import socket
import subprocess
import sys
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
from tqdm import tqdm

from vinenav.bench.timing import Timing
from vinenav.core.camera import Intrinsics
from vinenav.errors import DeviceError, UsageError
from vinenav.synthetic.scenes import RowScene, render

DEPTH = "/camera/camera/aligned_depth_to_color/image_raw"
COLOUR = "/camera/camera/color/image_raw"
# The ROS 1 node's defaults (vinenav.ros.config.ROS1_DEFAULTS) in the root namespace.
DEPTH_ROS1 = "/camera/aligned_depth_to_color/image_raw"
COLOUR_ROS1 = "/camera/color/image_raw"


def frames(width: int, height: int, n: int = 8) -> list[tuple[bytes, bytes]]:
    """``n`` (depth 16UC1 bytes, rgb8 bytes) pairs of a lane seen at yaws from -20 to 20 deg."""
    scale = width / 640
    intr = Intrinsics(width=width, height=height, fx=387.3 * scale, fy=387.3 * scale,
                      cx=width / 2, cy=height / 2)  # fmt: skip
    out = []
    for yaw in np.linspace(-20, 20, n):
        depth, rgb = render(RowScene(yaw_deg=float(yaw), noise_k=0.005), intr, seed=int(yaw + 100))
        out.append((depth.astype("<u2").tobytes(), rgb.tobytes()))
    return out


@dataclass(frozen=True)
class MiddlewareBench:
    """One run of the middleware benchmark."""

    middleware: Literal["ros2", "ros1"] = "ros2"
    frames: int = 300  # frame pairs to send
    rate_hz: float = 30.0  # pairs per second
    width_px: int = 640
    height_px: int = 480
    mode: Literal["dual", "depth", "cnn"] = "dual"
    model: str = "none"  # 'default', a path or 'none'
    out: Path | None = None  # the JSON file; default runs/ros/bench_MIDDLEWARE.json
    fastdds_profile: Path | None = None  # ROS 2: Fast DDS XML profile for node and driver
    reliable: bool = False  # ROS 2: reliable image subscriptions

    def __post_init__(self) -> None:
        if self.middleware not in ("ros2", "ros1"):
            raise UsageError(f"middleware must be 'ros2' or 'ros1', got {self.middleware!r}")
        if self.frames < 1:
            raise UsageError(f"frames must be >= 1, got {self.frames}")
        if not self.rate_hz > 0:
            raise UsageError(f"rate must be > 0 Hz, got {self.rate_hz:g}")
        if self.width_px < 2 or self.height_px < 2:
            raise UsageError(f"size must be at least 2x2, got {self.width_px}x{self.height_px}")
        if self.fastdds_profile is not None and not self.fastdds_profile.is_file():
            raise FileNotFoundError(f"{self.fastdds_profile}: no such file")

    @property
    def out_path(self) -> Path:
        return self.out or Path("runs/ros") / f"bench_{self.middleware}.json"


def parse_size(text: str) -> tuple[int, int]:
    """``"WIDTHxHEIGHT"`` -> (width, height)."""
    w, sep, h = text.lower().partition("x")
    if not sep or not w.isdigit() or not h.isdigit():
        raise UsageError(f"size must be WIDTHxHEIGHT, e.g. 640x480, got {text!r}")
    return int(w), int(h)


def _latency_ms(seconds: list[float]) -> dict[str, float | None]:
    if not seconds:
        return {"median": None, "p95": None, "max": None}
    t = Timing.of_seconds(seconds)
    return {
        "median": round(t.median_ms, 3),
        "p95": round(t.percentile_ms(95), 3),
        "max": round(t.max_ms, 3),
    }


class _Ros2:
    def __init__(self, reliable: bool = False) -> None:
        if os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE") != "LOCALHOST":
            raise UsageError(
                "set ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST and run inside `unshare -n`"
            )
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import QoSProfile, ReliabilityPolicy, qos_profile_sensor_data
        from sensor_msgs.msg import Image
        from std_msgs.msg import String

        self.Image = Image
        rclpy.init()
        self.rclpy = rclpy
        self.node = rclpy.create_node("vinenav_bench")
        # A reliable publisher, like the RealSense driver's default, for reliable subscriptions
        qos = (
            QoSProfile(depth=5, reliability=ReliabilityPolicy.RELIABLE)
            if reliable
            else (qos_profile_sensor_data)
        )
        self.pubs = {
            "depth": self.node.create_publisher(Image, DEPTH, qos),
            "colour": self.node.create_publisher(Image, COLOUR, qos),
        }
        self.on_state: Any = None
        self.sub = self.node.create_subscription(String, "/vinenav/state", self._state, 100)
        self.executor = SingleThreadedExecutor()
        self.executor.add_node(self.node)
        self._spin = threading.Thread(target=self._run, daemon=True)
        self._stop = threading.Event()
        self._spin.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            self.executor.spin_once(timeout_sec=0.01)

    def _state(self, msg: Any) -> None:
        if self.on_state is not None:
            self.on_state(msg.data)

    def node_cmd(self, overrides: dict[str, str]) -> list[str]:
        cmd = [sys.executable, "-m", "vinenav.ros.ros2_node", "--ros-args"]
        for k, v in overrides.items():
            cmd += ["-p", f"{k}:={v}"]
        return cmd

    def ready(self) -> bool:
        return all(p.get_subscription_count() > 0 for p in self.pubs.values()) and (
            self.sub.get_publisher_count() > 0
        )

    def publish(self, stream: str, w: int, h: int, data: bytes, ms: int) -> None:
        enc, bpp = ("16UC1", 2) if stream == "depth" else ("rgb8", 3)
        msg = self.Image(height=h, width=w, encoding=enc, step=w * bpp)
        msg.data = data
        msg.header.stamp.sec, msg.header.stamp.nanosec = ms // 1000, (ms % 1000) * 1_000_000
        self.pubs[stream].publish(msg)

    def close(self) -> None:
        self._stop.set()
        self._spin.join(timeout=2)
        self.node.destroy_node()
        self.rclpy.shutdown()


class _Ros1:
    def __init__(self) -> None:
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            port = s.getsockname()[1]
        os.environ.update(
            ROS_MASTER_URI=f"http://127.0.0.1:{port}", ROS_IP="127.0.0.1", ROS_HOSTNAME="127.0.0.1"
        )
        self.master = subprocess.Popen(
            [sys.executable, "/usr/bin/rosmaster", "--core", "-p", str(port)],
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        end = time.monotonic() + 20
        while time.monotonic() < end:
            with socket.socket() as s:
                if s.connect_ex(("127.0.0.1", port)) == 0:
                    break
            time.sleep(0.1)
        import rospy
        from sensor_msgs.msg import Image
        from std_msgs.msg import String

        self.rospy, self.Image = rospy, Image
        rospy.init_node("vinenav_bench", disable_signals=True)
        self.pubs = {
            "depth": rospy.Publisher(DEPTH_ROS1, Image, queue_size=5),
            "colour": rospy.Publisher(COLOUR_ROS1, Image, queue_size=5),
        }
        self.on_state: Any = None
        self.sub = rospy.Subscriber("/vinenav/state", String, self._state)

    def _state(self, msg: Any) -> None:
        if self.on_state is not None:
            self.on_state(msg.data)

    def node_cmd(self, overrides: dict[str, str]) -> list[str]:
        args = [f"_{k.replace('.', '/')}:={v}" for k, v in overrides.items()]
        return [sys.executable, "-m", "vinenav.ros.ros1_node", *args]

    def ready(self) -> bool:
        return all(p.get_num_connections() > 0 for p in self.pubs.values()) and (
            self.sub.get_num_connections() > 0
        )

    def publish(self, stream: str, w: int, h: int, data: bytes, ms: int) -> None:
        enc, bpp = ("16UC1", 2) if stream == "depth" else ("rgb8", 3)
        msg = self.Image(height=h, width=w, encoding=enc, step=w * bpp, data=data)
        msg.header.stamp = self.rospy.Time(ms // 1000, (ms % 1000) * 1_000_000)
        self.pubs[stream].publish(msg)

    def close(self) -> None:
        self.rospy.signal_shutdown("bench done")
        self.master.terminate()
        self.master.wait(timeout=10)


def run(args: MiddlewareBench) -> dict[str, Any]:
    """Run the benchmark; writes its JSON (and the latency histogram beside it) and returns
    the record."""
    if args.fastdds_profile is not None:  # read by the middleware of this process and the node's
        os.environ["FASTRTPS_DEFAULT_PROFILES_FILE"] = str(args.fastdds_profile.resolve())
    out = args.out_path
    out.parent.mkdir(parents=True, exist_ok=True)
    w, h = args.width_px, args.height_px
    pairs = frames(w, h)
    mw: _Ros1 | _Ros2 = _Ros2(args.reliable) if args.middleware == "ros2" else _Ros1()
    sent: dict[int, float] = {}
    got: dict[int, float] = {}
    sources: dict[str, int] = {}
    reasons: dict[str, int] = {}

    def on_state(text: str) -> None:
        now = time.perf_counter()
        state = json.loads(text)
        if state["stamp"] is None:
            return  # watchdog or shutdown, not a frame's answer
        ms = round(state["stamp"] * 1000)
        if ms in got:
            return
        got[ms] = now
        sources[state["source"]] = sources.get(state["source"], 0) + 1
        if state["source"] == "stop":
            reasons[state["reason"]] = reasons.get(state["reason"], 0) + 1

    mw.on_state = on_state
    overrides = {"planner.model": args.model, "planner.mode": args.mode}
    if args.reliable:
        overrides["ros.image_reliability"] = "reliable"
    log = open(out.with_suffix(".node.log"), "wb")  # noqa: SIM115
    proc = subprocess.Popen(mw.node_cmd(overrides), stdout=log, stderr=subprocess.STDOUT)
    try:
        end = time.monotonic() + 60
        while not mw.ready() and proc.poll() is None and time.monotonic() < end:
            time.sleep(0.05)
        if not mw.ready():
            raise DeviceError(f"the node did not come up (see {log.name})")
        time.sleep(0.5)
        period = 1.0 / args.rate_hz
        t_next = time.perf_counter()
        start = t_next
        for i in tqdm(range(args.frames), desc=f"{args.middleware} frames", unit="pair"):
            ms = 1_000_000 + i * 33
            depth, rgb = pairs[i % len(pairs)]
            mw.publish("depth", w, h, depth, ms)
            mw.publish("colour", w, h, rgb, ms)
            sent[ms] = time.perf_counter()
            t_next += period
            time.sleep(max(0.0, t_next - time.perf_counter()))
        duration = time.perf_counter() - start
        time.sleep(1.0)
    finally:
        mw.on_state = None
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            proc.kill()
        mw.close()
        log.close()
    latencies = [got[ms] - t for ms, t in sent.items() if ms in got]
    title = (
        f"{args.middleware} node, {w}x{h} at {args.rate_hz:g} Hz: {len(latencies)}/{len(sent)} "
        "commands"
    )
    png = plot_latency([x * 1000 for x in latencies], out.with_suffix(".png"), title)
    result = {
        "plot": str(png) if png else None,
        "middleware": args.middleware,
        "size": [w, h],
        "rate_hz_requested": args.rate_hz,
        "frames_sent": len(sent),
        "commands_received": len(latencies),
        "dropped_fraction": round(1 - len(latencies) / max(1, len(sent)), 4),
        "command_rate_hz": round(len(latencies) / duration, 2),
        "latency_ms": _latency_ms(latencies),
        "sources": sources,
        "stop_reasons": reasons,
        "mode": args.mode,
        "model": args.model,
        "fastdds_profile": str(args.fastdds_profile) if args.fastdds_profile else None,
        "image_reliability": (
            "tcpros"
            if args.middleware == "ros1"
            else "reliable"
            if args.reliable
            else "best_effort"
        ),
        "machine": f"{platform.machine()}, {os.cpu_count()} cores, "
        f"Python {platform.python_version()}",
    }
    out.write_text(json.dumps(result, indent=2) + "\n", encoding="utf-8")
    return result


def plot_latency(latencies_ms: list[float], path: Path, title: str) -> Path | None:
    """A histogram of the latencies next to the JSON; None where matplotlib is missing
    (.venv-ros1 has no matplotlib)."""
    from vinenav.viz.figure import figure

    try:
        import matplotlib  # noqa: F401
    except ImportError:
        return None
    with figure(path, figsize=(6, 3.2)) as (_, ax):
        ax.hist(latencies_ms, bins=40, color="#3a7", edgecolor="black", linewidth=0.3)
        if latencies_ms:
            med = float(np.median(latencies_ms))
            ax.axvline(med, color="black", linestyle="--", label=f"median {med:.1f} ms")
            ax.legend()
        ax.set_xlabel("frame published -> state received (ms)")
        ax.set_ylabel("frame pairs")
        ax.set_title(title, fontsize=9)
    return path
