"""The closed loop through a real ROS 2 node: the MuJoCo block simulator plays the robot's
drivers, the vinenav node (a separate process) drives, in lockstep.

Per control step the bridge publishes what a RealSense and a wheel odometer would: the
camera_info of the depth stream, the simulator's drifting wheel odometry
(``nav_msgs/Odometry``, :mod:`vinenav.sim.odometry`), then the depth image (``16UC1`` mm)
and the colour image (``rgb8``), all stamped with the simulation time (and ``/clock``). It
then waits for the node's ``TwistStamped`` on ``cmd_vel`` whose header stamp is that
frame's, and the ``~/state`` of that frame, applies the command to the simulated robot and
steps. A frame without an answer within ``timeout_s`` (wall clock) is driven with zero
velocity and counted; so is a frame the node only reports on (switched off by
``~/enable``). The simulation waits for the node, so the frames' timing does not depend
on the machine's speed.

The odometry and its frame: camera_info and odometry are published before the images; the
node takes its odometry subscription's callbacks before the images' in a wake (made first)
and, on each image, any odometry that arrived since the wake began
(:meth:`vinenav.ros.ros2_node.NodeIO._take_odometry`), so a pair is planned on the odometry
sent with it (DDS does not promise the order across topics: tested on one host's loopback).
Waiting for the reliable odometry's acknowledgement instead costs up to Fast DDS's heartbeat
period per frame.

The node's settings for the bridge (:data:`BRIDGE_ROS`): disabled at start-up (the bridge
switches it on per episode, after giving it the block's row spacing as
``block.row_spacing_m``), ``ros.block_follow``, reliable image subscriptions (a lost frame
would be a missed step), no telemetry topics, and a watchdog timeout of 10 s: the watchdog
runs on receive times, and a loaded machine may take longer than the default 0.5 s between
two simulated frames, which would stop the robot and reset the planner.

Only the bridge imports MuJoCo and rclpy together; the node and :mod:`vinenav.core` never
import MuJoCo. ``vinenav sim --block ROWS --through-ros2`` runs it.
"""

from __future__ import annotations

import contextlib
import importlib.util
import json
import logging
import math
import os
import platform
import signal
import subprocess
import time
from collections.abc import Mapping
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import gymnasium
import numpy as np

from vinenav.config import replace_paths, to_mapping
from vinenav.core.camera import Intrinsics, scaled
from vinenav.core.settings import VinenavConfig
from vinenav.core.types import BlockPhase, BlockState, Command, Source
from vinenav.ros.config import RosConfig
from vinenav.ros.convert import split_stamp
from vinenav.ros.params import NodeConfig, params_yaml
from vinenav.sim.block import BlockSimulation, block_metrics, block_summary
from vinenav.sim.config import SimConfig
from vinenav.sim.wrappers import EpisodeLog, EpisodeRecorder, make_env

log = logging.getLogger(__name__)

#: Wall-clock seconds the bridge waits for the node's command for a frame.
COMMAND_TIMEOUT_S = 5.0
#: The node's ``ros.*`` settings for the bridge (see the module docstring).
BRIDGE_ROS: Mapping[str, Any] = {
    "start_enabled": False,
    "block_follow": True,
    "image_reliability": "reliable",
    "watchdog_timeout_s": 10.0,
    "cmd_type": "twist_stamped",
    "use_camera_info": True,
    "publish_telemetry": False,
}
#: realsense-ros stamps aligned depth and colour with the colour optical frame.
COLOR_FRAME = "camera_color_optical_frame"
DEPTH_FRAME = "camera_depth_optical_frame"
LAUNCH = Path(__file__).resolve().parents[1] / "ros" / "launch" / "vinenav.launch.py"


def bridge_node_config(vin: VinenavConfig, ros: RosConfig | None = None) -> NodeConfig:
    """The node's configuration for the bridge: the planner's settings as they are, the
    ``ros.*`` settings of :data:`BRIDGE_ROS` on top of ``ros`` (the defaults if None)."""
    return NodeConfig(vin, replace(ros or RosConfig(), **BRIDGE_ROS))


def frame_intrinsics(sim: SimConfig, width: int, height: int) -> Intrinsics:
    """The simulated depth stream's intrinsics at the rendered size (aligned: the colour
    camera's), as its camera_info carries them."""
    cam = sim.camera
    return scaled(cam.color if cam.aligned else cam.depth, width, height)


@dataclass(frozen=True)
class Reply:
    """The node's answer to one frame: the command applied (zero where none came), the
    frame's ``~/state`` (None: none came) and why no command came ('' when one did)."""

    command: Command
    state: dict[str, Any] | None
    missing: str = ""


@dataclass
class BridgeStats:
    frames: int = 0
    commands: int = 0
    #: frames without a command within the timeout (driven with zero velocity)
    timeouts: int = 0
    #: frames the node only reported on (switched off: no command, zero velocity)
    disabled: int = 0
    #: frames whose ~/state did not come
    states_missing: int = 0
    #: commands on cmd_vel for no frame (the switch's zero, a watchdog stop)
    other_commands: int = 0

    def as_dict(self) -> dict[str, int]:
        return dict(self.__dict__)


def _private(name: str, fqn: str) -> str:
    return fqn + name[1:] if name.startswith("~") else name


def _launch_module() -> Any:
    spec = importlib.util.spec_from_file_location("vinenav_launch", LAUNCH)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


class NodeProcess:
    """The vinenav ROS 2 node as its own process, started from the launch file's command
    line with a parameter file written from ``config`` (``workdir/vinenav_bridge.yaml``);
    its output goes to ``workdir/node.log``."""

    def __init__(
        self, config: NodeConfig, workdir: Path, name: str = "vinenav", namespace: str = ""
    ) -> None:
        workdir.mkdir(parents=True, exist_ok=True)
        params = workdir / "vinenav_bridge.yaml"
        params.write_text(params_yaml(config), encoding="utf-8")
        self.command = _launch_module().node_command(
            params_file=params, name=name, namespace=namespace
        )
        self.log_path = workdir / "node.log"
        self.fqn = f"{namespace.rstrip('/')}/{name}" if namespace else f"/{name}"
        with self.log_path.open("wb") as out:
            self.proc = subprocess.Popen(
                self.command, stdout=out, stderr=subprocess.STDOUT, env=dict(os.environ)
            )

    def stop(self) -> int | None:
        """SIGINT (the node's zero command on the way out), then SIGKILL after 10 s."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(10.0)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait(5.0)
        return self.proc.returncode


class Ros2Bridge:
    """The robot's drivers for one vinenav node (full name ``node``), in its own rclpy
    context; topics as the node's ``ros`` settings name them. See the module docstring."""

    def __init__(
        self,
        ros: RosConfig,
        node: str = "/vinenav",
        timeout_s: float = COMMAND_TIMEOUT_S,
        aligned: bool = True,
    ) -> None:
        import rclpy
        from geometry_msgs.msg import TwistStamped
        from nav_msgs.msg import Odometry
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.parameter_client import AsyncParameterClient
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from rosgraph_msgs.msg import Clock
        from sensor_msgs.msg import CameraInfo, Image
        from std_msgs.msg import String
        from std_srvs.srv import SetBool

        if not timeout_s > 0:
            raise ValueError(f"timeout_s must be positive, got {timeout_s}")
        self._types = {"Image": Image, "CameraInfo": CameraInfo, "Odometry": Odometry}
        self._Clock = Clock
        self.timeout_s = timeout_s
        self.fqn = node
        self.depth_frame = COLOR_FRAME if aligned else DEPTH_FRAME
        self.context = rclpy.Context()
        rclpy.init(args=[], context=self.context)
        namespace = node.rsplit("/", 1)[0] or "/"
        self.node = rclpy.create_node(
            "vinenav_sim_bridge", namespace=namespace, context=self.context
        )
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        reliable = QoSProfile(depth=5, reliability=ReliabilityPolicy.RELIABLE)
        pub = self.node.create_publisher
        self.pubs = {
            "depth": pub(Image, ros.depth_topic, reliable),
            "color": pub(Image, ros.color_topic, reliable),
            "info": pub(CameraInfo, ros.camera_info_topic, reliable),
            "odom": pub(Odometry, ros.odom_topic, QoSProfile(depth=10)),
            "clock": pub(Clock, "/clock", 10),
        }
        #: every command the node published: ((sec, nanosec), linear m/s, angular rad/s)
        self.commands: list[tuple[tuple[int, int], float, float]] = []
        #: every ~/state (JSON) and ~/block_state the node published, in order
        self.states: list[dict[str, Any]] = []
        self.block_states: list[dict[str, Any]] = []
        self._cmds: dict[tuple[int, int], tuple[float, float]] = {}
        self._by_stamp: dict[float, dict[str, Any]] = {}
        self.stats = BridgeStats()
        sub = self.node.create_subscription
        self.cmd_sub = sub(TwistStamped, ros.cmd_topic, self._on_cmd, 50)
        self.state_sub = sub(String, _private(ros.state_topic, node), self._on_state, 50)
        self.block_sub = sub(String, f"{node}/block_state", self._on_block, 50)
        self.enable = self.node.create_client(SetBool, f"{node}/enable")
        self._SetBool = SetBool
        self.params = AsyncParameterClient(self.node, node)

    # -- plumbing -------------------------------------------------------------------------

    def _on_cmd(self, msg: Any) -> None:
        stamp = (int(msg.header.stamp.sec), int(msg.header.stamp.nanosec))
        value = (float(msg.twist.linear.x), float(msg.twist.angular.z))
        self.commands.append((stamp, *value))
        self._cmds[stamp] = value

    def _on_block(self, msg: Any) -> None:
        self.block_states.append(json.loads(msg.data))

    def _on_state(self, msg: Any) -> None:
        state = json.loads(msg.data)
        self.states.append(state)
        if state.get("stamp") is not None:
            self._by_stamp[float(state["stamp"])] = state

    def spin_until(self, done: Any, timeout_s: float) -> bool:
        end = time.monotonic() + timeout_s
        while not done():
            if time.monotonic() > end:
                return bool(done())
            self.executor.spin_once(timeout_sec=0.005)
        return True

    def wait_ready(self, proc: NodeProcess | None = None, timeout_s: float = 60.0) -> None:
        """Until the node subscribes to the frames and odometry, publishes commands and
        states and offers ``~/enable`` and its parameters (or its process ends: an error)."""

        def ready() -> bool:
            if proc is not None and proc.proc.poll() is not None:
                return True
            return (
                all(self.pubs[k].get_subscription_count() > 0 for k in ("depth", "color", "odom"))
                and self.cmd_sub.get_publisher_count() > 0
                and self.state_sub.get_publisher_count() > 0
                and self.enable.service_is_ready()
                and self.params.services_are_ready()
            )

        ok = self.spin_until(ready, timeout_s)
        if proc is not None and proc.proc.poll() is not None:
            raise RuntimeError(
                f"the node exited with {proc.proc.returncode}; its log: {proc.log_path}"
            )
        if not ok:
            missing = {
                **{k: self.pubs[k].get_subscription_count() for k in ("depth", "color", "odom")},
                "cmd": self.cmd_sub.get_publisher_count(),
                "state": self.state_sub.get_publisher_count(),
                "enable": self.enable.service_is_ready(),
                "params": self.params.services_are_ready(),
            }
            raise RuntimeError(
                f"the node {self.fqn} did not come up within {timeout_s:g} s: {missing}"
            )

    def set_enabled(self, on: bool) -> str:
        """``~/enable`` (std_srvs/SetBool): the node's answer."""
        future = self.enable.call_async(self._SetBool.Request(data=on))
        if not self.spin_until(future.done, 10.0):
            raise RuntimeError(f"{self.fqn}/enable did not answer")
        return str(future.result().message)

    def set_params(self, values: Mapping[str, Any]) -> None:
        """Set the node's parameters; a refusal raises with the node's reason."""
        from rclpy.parameter import Parameter

        future = self.params.set_parameters([Parameter(k, value=v) for k, v in values.items()])
        if not self.spin_until(future.done, 10.0):
            raise RuntimeError(f"{self.fqn}: the parameter service did not answer")
        for name, result in zip(values, future.result().results, strict=True):
            if not result.successful:
                raise RuntimeError(f"{self.fqn} refused {name}: {result.reason}")

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        with contextlib.suppress(Exception):
            self.context.try_shutdown()

    # -- one step -------------------------------------------------------------------------

    def _stamped(self, msg: Any, stamp: tuple[int, int], frame_id: str) -> Any:
        msg.header.stamp.sec, msg.header.stamp.nanosec = stamp
        msg.header.frame_id = frame_id
        return msg

    def publish_camera_info(self, intr: Intrinsics, stamp: tuple[int, int]) -> None:
        info = self._types["CameraInfo"](width=intr.width, height=intr.height)
        info.k = [intr.fx, 0.0, intr.cx, 0.0, intr.fy, intr.cy, 0.0, 0.0, 1.0]
        info.p = [intr.fx, 0.0, intr.cx, 0.0, 0.0, intr.fy, intr.cy, 0.0, 0.0, 0.0, 1.0, 0.0]
        info.r = [1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
        info.distortion_model = "plumb_bob"
        info.d = [0.0] * 5
        self.pubs["info"].publish(self._stamped(info, stamp, self.depth_frame))

    def publish_odometry(self, odom: tuple[float, float, float], stamp: tuple[int, int]) -> None:
        """The wheel odometry's pose (the twist stays zero: the node reads the pose only)."""
        msg = self._types["Odometry"]()
        msg.child_frame_id = "base_link"
        x, y, yaw = odom
        msg.pose.pose.position.x, msg.pose.pose.position.y = float(x), float(y)
        msg.pose.pose.orientation.z = math.sin(yaw / 2.0)
        msg.pose.pose.orientation.w = math.cos(yaw / 2.0)
        self.pubs["odom"].publish(self._stamped(msg, stamp, "odom"))

    def _image(self, array: np.ndarray, encoding: str, stamp: tuple[int, int], fid: str) -> Any:
        h, w = array.shape[:2]
        data = np.ascontiguousarray(array)
        msg = self._types["Image"](
            height=h, width=w, encoding=encoding, step=data.strides[0], is_bigendian=0
        )
        msg.data = data.tobytes()
        return self._stamped(msg, stamp, fid)

    def exchange(
        self,
        stamp_s: float,
        depth_mm: np.ndarray,
        rgb: np.ndarray,
        odom: tuple[float, float, float] | None,
        intrinsics: Intrinsics,
    ) -> Reply:
        """One frame out, the node's command for it back (see the module docstring)."""
        from builtin_interfaces.msg import Time

        if depth_mm.dtype != np.uint16:
            raise TypeError(f"depth must be uint16 millimetres, got {depth_mm.dtype}")
        stamp = split_stamp(stamp_s)
        self.pubs["clock"].publish(self._Clock(clock=Time(sec=stamp[0], nanosec=stamp[1])))
        self.publish_camera_info(intrinsics, stamp)
        if odom is not None:
            self.publish_odometry(odom, stamp)
        self.pubs["depth"].publish(
            self._image(depth_mm.astype("<u2"), "16UC1", stamp, self.depth_frame)
        )
        self.pubs["color"].publish(self._image(rgb, "rgb8", stamp, COLOR_FRAME))
        self.stats.frames += 1
        # the node's stamp: its float of the header, exactly as it computes it
        key = stamp[0] + stamp[1] * 1e-9

        def answered() -> bool:
            state = self._by_stamp.get(key)
            if state is not None and state.get("enabled") is False:
                return True
            return state is not None and stamp in self._cmds

        self.spin_until(answered, self.timeout_s)
        state = self._by_stamp.pop(key, None)
        value = self._cmds.pop(stamp, None)
        self._drop_older(key)
        if state is None:
            self.stats.states_missing += 1
        block = _block_state(state)
        if value is None:
            if state is not None and state.get("enabled") is False:
                self.stats.disabled += 1
                why = f"the node is switched off (~/enable): {state.get('reason', '')}"
            else:
                self.stats.timeouts += 1
                why = f"no command from {self.fqn} within {self.timeout_s:g} s"
            return Reply(replace(Command.stop(why), block=block), state, why)
        self.stats.commands += 1
        source = Source(state["source"]) if state is not None else Source.STOP
        reason = str(state.get("reason", "")) if state is not None else "(no state)"
        elapsed = float(state.get("elapsed_ms") or 0.0) / 1000.0 if state is not None else 0.0
        return Reply(Command(*value, source, reason, elapsed_s=elapsed, block=block), state)

    def _drop_older(self, key: float) -> None:
        """Answers to frames before this one (late ones) are not waited for any more."""
        for k in [k for k in self._by_stamp if k < key]:
            del self._by_stamp[k]
        for s in [s for s in self._cmds if s[0] + s[1] * 1e-9 < key]:
            del self._cmds[s]

    @property
    def phases(self) -> list[str]:
        """The phases ~/block_state reported so far, each run of one phase once."""
        return phase_runs(self.block_states)


def phase_runs(block_states: list[dict[str, Any]]) -> list[str]:
    """The phases of ~/block_state messages, each run of one phase once."""
    out: list[str] = []
    for b in block_states:
        if not out or out[-1] != b["phase"]:
            out.append(str(b["phase"]))
    return out


def _block_state(state: Mapping[str, Any] | None) -> BlockState | None:
    b = None if state is None else state.get("block")
    if not b:
        return None
    return BlockState(
        BlockPhase(b["phase"]), int(b["row"]), int(b["rows"]), int(b["turns"]), b["why"]
    )


class BlockEpisode:
    """One block episode through the node, step by step: ``reset(seed)`` gives the node the
    world's row spacing and switches it on; each :meth:`step` is one frame and its command.
    ``stamp_base_s`` is added to the simulation time: the node refuses frames older than
    the ones it has seen, so every episode's stamps follow the previous one's."""

    def __init__(
        self,
        bridge: Ros2Bridge,
        env: gymnasium.Env[Any, Any],
        sim: SimConfig,
        seed: int | None,
        stamp_base_s: float = 0.0,
    ) -> None:
        self.bridge, self.sim = bridge, sim
        self.recorder = env if isinstance(env, EpisodeRecorder) else EpisodeRecorder(env)
        self.stamp_base_s = stamp_base_s
        self.obs, self.info = self.recorder.reset(seed=seed)
        self.done = False
        self.replies: list[Reply] = []
        self.commands_before = len(bridge.commands)
        bridge.set_params({"block.row_spacing_m": float(self.info["row_spacing_m"])})
        h, w = self.obs["depth"].shape[:2]
        self.intrinsics = frame_intrinsics(sim, w, h)
        message = bridge.set_enabled(True)
        if message != "enabled":
            raise RuntimeError(f"{bridge.fqn}/enable true answered {message!r}")

    @property
    def stamp_s(self) -> float:
        return self.stamp_base_s + float(self.info["time_s"])

    def step(self) -> Reply:
        if self.done:
            raise RuntimeError("the episode is over")
        odom = self.info.get("odom")
        reply = self.bridge.exchange(
            self.stamp_s,
            self.obs["depth"],
            self.obs["rgb"],
            None if odom is None else (float(odom[0]), float(odom[1]), float(odom[2])),
            self.intrinsics,
        )
        self.replies.append(reply)
        self.obs, _reward, terminated, truncated, self.info = self.recorder.step(reply.command)
        self.done = bool(terminated or truncated)
        return reply

    @property
    def log(self) -> EpisodeLog:
        return self.recorder.episodes[-1]

    def finish(self) -> str:
        """Switch the node off (its zero command ends the episode's commands)."""
        return self.bridge.set_enabled(False)


def check_limits(
    commands: list[tuple[tuple[int, int], float, float]], vin: VinenavConfig
) -> list[str]:
    """The commands outside the configured limits (0 <= linear <= control.max_linear_m_s,
    |angular| <= control.max_angular_rad_s, finite), as texts; empty when all are within."""
    c = vin.control
    bad = []
    for stamp, lin, ang in commands:
        if not (
            math.isfinite(lin)
            and math.isfinite(ang)
            and 0.0 <= lin <= c.max_linear_m_s
            and abs(ang) <= c.max_angular_rad_s
        ):
            bad.append(f"{stamp}: linear {lin}, angular {ang}")
    return bad


def simulate_block_ros2(
    vin: VinenavConfig,
    sim: SimConfig,
    episodes: int,
    seed: int,
    workdir: Path,
    *,
    command: str = "vinenav sim --block --through-ros2",
    timeout_s: float = COMMAND_TIMEOUT_S,
    json_path: Path | None = None,
    progress: bool = True,
) -> BlockSimulation:
    """``episodes`` block episodes driven through a vinenav node process started here
    (its log and parameter file under ``workdir``): the figures of
    :func:`vinenav.sim.block.simulate_block`, plus ``ros2``: the bridge's counts, the
    phases ~/block_state reported per episode and the commands outside the limits."""
    from tqdm import tqdm

    if sim.block.rows < 1:
        raise ValueError("simulate_block_ros2 needs sim.block.rows >= 1")
    b = sim.block  # the node's block is the world's
    keys = ("rows", "skip", "first", "headland_m")
    vin = replace_paths(vin, {f"block.{k}": getattr(b, k) for k in keys})
    start = time.perf_counter()
    config = bridge_node_config(vin)
    proc = NodeProcess(config, workdir)
    per: list[dict[str, Any]] = []
    phases: list[list[str]] = []
    logs: list[EpisodeLog] = []
    bridge: Ros2Bridge | None = None
    try:
        bridge = Ros2Bridge(config.ros, proc.fqn, timeout_s, sim.camera.aligned)
        bridge.wait_ready(proc)
        base = 0.0
        with make_env(sim) as env:
            recorder = EpisodeRecorder(env)
            bar = tqdm(
                total=episodes, desc="sim block (ROS 2)", unit="episode", disable=not progress
            )
            try:
                for i in range(episodes):
                    seen = len(bridge.block_states)
                    episode = BlockEpisode(bridge, recorder, sim, seed + i, base)
                    while not episode.done:
                        episode.step()
                        if proc.proc.poll() is not None:  # else every frame would time out
                            raise RuntimeError(
                                f"the node exited with {proc.proc.returncode} in episode {i}; "
                                f"its log: {proc.log_path}"
                            )
                    episode.finish()
                    base = episode.stamp_s + 1.0
                    logs.append(episode.log)
                    per.append(block_metrics(episode.log, sim.block.rows, sim.block.skip))
                    phases.append(phase_runs(bridge.block_states[seen:]))
                    bar.set_postfix_str(f"{per[-1]['outcome']}, rows {per[-1]['rows_done']}")
                    bar.update(1)
            finally:
                bar.close()
        stats = bridge.stats.as_dict()
        stats["other_commands"] = len(bridge.commands) - stats["commands"]
        outside = check_limits(bridge.commands, vin)
    finally:
        if bridge is not None:
            bridge.close()
        code = proc.stop()
    figures = {
        "command": command,
        "seed": seed,
        "vineyard": sim.vineyard,
        "block": to_mapping(sim.block),
        "follower": to_mapping(vin.block),
        "sunlight_share": sim.sensor.sunlight_share,
        "classifier": {"model": vin.planner.model},
        "total": block_summary(per),
        "per_episode": per,
        "ros2": {
            "node_command": proc.command,
            "node_exit_code": code,
            "node_log": str(proc.log_path),
            "bridge_ros": dict(BRIDGE_ROS),
            "command_timeout_s": timeout_s,
            **stats,
            "commands_outside_limits": outside,
            "phases": phases,
        },
        "wall_s": round(time.perf_counter() - start, 1),
        "machine": f"{platform.machine()} {platform.system()}, Python {platform.python_version()}",
        "sim_config": to_mapping(sim),
    }
    if json_path is not None:
        json_path.parent.mkdir(parents=True, exist_ok=True)
        json_path.write_text(json.dumps(figures, indent=2) + "\n", encoding="utf-8")
    return BlockSimulation(figures, logs)


def format_ros2_summary(figures: Mapping[str, Any]) -> str:
    """The lines ``--through-ros2`` adds to the block summary."""
    r = figures["ros2"]
    lines = [
        f"through ROS 2: {r['frames']} frames, {r['commands']} commands, {r['timeouts']} "
        f"without a command within {r['command_timeout_s']:g} s, {r['disabled']} while "
        f"switched off, {r['other_commands']} other commands (the switch's zeros), "
        f"{len(r['commands_outside_limits'])} outside the limits",
    ]
    for i, runs in enumerate(r["phases"]):
        lines.append(f"episode {i} ~/block_state: " + " -> ".join(runs))
    return "\n".join(lines)
