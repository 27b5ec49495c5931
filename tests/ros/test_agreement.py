"""The ways into the planner agree: one recorded sequence, the same commands and reasons.

One recording of camera messages (:func:`recording`) -- 20 frames of synthetic vineyard views
at 160 x 120 with different yaws and offsets, an obstacle close ahead, a wall, frames whose
depth is unusable (so the tiny ONNX model of ros_helpers decides, once below its confidence),
one bgr8 colour message, a mono8 and a half-size colour message (refused: a stop with the
reason) and one depth message whose colour message was dropped -- exists in two depth variants
that carry the same readings: ``16UC1`` (uint16 mm, with readings beyond
``camera.max_depth_mm`` = 8000 up to 65535 and zeros) and ``32FC1`` (float32 metres, the same
readings, and NaN, +inf, 0 and negative values where the 16UC1 frame has no reading).

It goes through every way into the planner:

(a) the ROS 2 node with real middleware (rclpy, Fast DDS, the launch file's command line):
    the messages are published and the node's state topic and TwistStamped commands read;
(b) ``vinenav replay`` on a rosbag2 of the same messages (mcap for 16UC1, sqlite3 for
    32FC1), read back from its commands bag (values) and commands CSV (sources, reasons);
(c) the Python API: the same message fields decoded by the one codec
    (:mod:`vinenav.io.images`; a message it refuses is a stop with its text), paired by
    :class:`vinenav.io.pairing.Pairer` as the node and bags pair, into
    ``vinenav.create_planner(...).step``;
(d) the simulator's frame-source path: the float-metre frames of the 32FC1 variant through the
    simulator's sensor layer (:class:`vinenav.sim.wrappers.SensorModel` with noise, holes,
    minimum range and colour jitter off: metres, inf = nothing hit -> the planner's uint16 mm)
    into :func:`vinenav.io.drive.drive`, the loop that runs ``vinenav sim``'s episodes.
    (d) cannot cover the MuJoCo rendering itself (the simulator draws its own frames from its
    own poses, and a recorded sequence cannot be fed to it), the closed loop (here a command
    moves nothing), the pairing and the dropped frame (the simulator always hands depth and
    colour over together), colour encodings or refused messages (it gives RGB arrays of the
    depth's size); it is compared on the 17 frames it applies to.

Every way must give, frame by frame (keyed by the depth stamp), the same linear and angular
velocity (exactly), source and reason, and no command for the dropped frame; the 16UC1 and
32FC1 variants must give the same commands as each other. Every way runs with one
configuration: the defaults (which the node's shipped parameter file holds) and the tiny model.

What disagreed when this test was written (both fixed): a refused message's reason in a replay
carried a "depth/color message on TOPIC: " prefix the node's reason lacks (vinenav.io.bags), and
the node refused depth and colour of different sizes with a wording of its own where the
planner, and so replay and the API, say "bad frame: RGB frame (...) and depth frame (...) differ
in size" (vinenav.ros.session).
"""

from __future__ import annotations

import functools
from collections.abc import Iterator
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from ros_helpers import INTR, H, Raw, W, row_end_side, tiny_model

import vinenav
from vinenav.cli.main import main
from vinenav.core.settings import VinenavConfig
from vinenav.errors import ImageError
from vinenav.io.images import ImageFields, depth_from_image, rgb_from_image
from vinenav.io.pairing import Pairer, Stream
from vinenav.io.sources import Frame
from vinenav.ros.config import RosConfig
from vinenav.synthetic.scenes import RowScene, render

DEPTH_TOPIC = "/camera/camera/aligned_depth_to_color/image_raw"
COLOR_TOPIC = "/camera/camera/color/image_raw"
MAX_MM = VinenavConfig().camera.max_depth_mm  # 8000
#: depth stamps of the two variants' first frames (ms), 100 ms apart after that; far after
#: the stamps ros_helpers gives the frames that check a node answers
START_MS = {"16UC1": 50_000_000, "32FC1": 60_000_000}
#: colour whose channels normalise to about the same value: the tiny model is unsure
UNSURE_RGB = (124, 116, 104)


@dataclass(frozen=True)
class Scene:
    """One frame of the recording and what the planner must do with it (by hand)."""

    name: str
    depth_mm: np.ndarray  # uint16, readings beyond MAX_MM included
    rgb: np.ndarray
    source: str  # the command's source
    color_encoding: str = "rgb8"
    dropped: bool = False  # the colour message never arrives
    #: the colour message is one the ways must refuse: "encoding" (mono8) or "size" (half)
    fault: str = ""
    command: tuple[float, float] | None = None  # (linear, angular) where known by hand
    turn_sign: float = 0.0  # sign the angular velocity must have, where geometry says


def _lane(yaw: float = 0.0, offset: float = 0.0, **scene: Any) -> tuple[np.ndarray, np.ndarray]:
    # range_m 25 with beyond "far": the row end and headland give readings up to 25 m
    return render(
        RowScene(yaw_deg=yaw, lateral_offset_m=offset, range_m=25.0, beyond="far", **scene),
        INTR,
        seed=0,
    )


def _solid(rgb: tuple[int, int, int]) -> np.ndarray:
    out = np.empty((H, W, 3), np.uint8)
    out[:] = rgb
    return out


@functools.cache  # rendered once; nothing changes the arrays
def scenes() -> tuple[Scene, ...]:
    no_depth = np.zeros((H, W), np.uint16)
    wall = np.full((H, W), 500, np.uint16)
    lane_rgb = _lane(5.0)[1]
    sparse, _ = _lane(-3.0)
    sparse[: int(H * 0.85)] = 0  # only the bottom rows keep readings: too few valid
    far = _lane(-8.0, 0.2)[0]
    far[5:40, 20:60] = 65535  # the largest reading a 16UC1 frame holds: beyond the range
    out = [
        Scene("yaw +15", *_lane(15.0), "depth", turn_sign=-row_end_side(15.0)),
        Scene("yaw -15", *_lane(-15.0), "depth", turn_sign=-row_end_side(-15.0)),
        Scene("yaw +8, offset +0.3", *_lane(8.0, 0.3), "depth"),
        Scene("yaw -5, offset -0.4", *_lane(-5.0, -0.4), "depth"),
        Scene("straight", *_lane(), "depth"),
        Scene("obstacle at 0.6 m", *_lane(obstacle_m=(0.0, 0.6, 1.0, 1.2)), "obstacle"),
        Scene("dropped colour", *_lane(10.0), "depth", dropped=True),
        Scene("yaw +10, bgr8", *_lane(10.0), "depth", "bgr8", turn_sign=-row_end_side(10.0)),
        Scene("no depth, red", no_depth, _solid((255, 0, 0)), "cnn", command=(0.3, -0.5)),
        Scene("no depth, blue", no_depth, _solid((0, 0, 255)), "cnn", command=(0.3, 0.5)),
        Scene("no depth, unsure", no_depth, _solid(UNSURE_RGB), "stop", command=(0.0, 0.0)),
        Scene("too few valid, lane", sparse, lane_rgb, "cnn"),
        Scene("yaw -8, offset +0.2, 65535", far, _lane(-8.0, 0.2)[1], "depth"),
        Scene("wall at 0.5 m", wall, _solid((90, 90, 90)), "obstacle", command=(0.0, 0.0)),
        Scene("yaw -10, offset +0.2", *_lane(-10.0, 0.2), "depth"),
        Scene("holes", *_lane(4.0, holes=6), "depth"),
        Scene("yaw +12", *_lane(12.0), "depth", turn_sign=-row_end_side(12.0)),
        Scene("colour mono8", *_lane(6.0), "stop", fault="encoding", command=(0.0, 0.0)),
        Scene("colour half size", *_lane(-6.0), "stop", fault="size", command=(0.0, 0.0)),
        Scene("back to normal", *_lane(-6.0), "depth"),
    ]
    assert all(s.depth_mm.shape == (H, W) for s in out)
    return tuple(out)


def depth_variant(mm: np.ndarray, encoding: str, index: int) -> np.ndarray:
    """The message's depth array: uint16 mm, or float32 metres where every reading the 16UC1
    frame lacks (0) is NaN, +inf, 0 or negative in turn, and a NaN block lies over the
    16UC1 frame's zeroed block (both: no reading)."""
    hole = (slice(60 + index % 3, 70), slice(100, 120))
    if encoding == "16UC1":
        out = mm.copy()
        out[hole] = 0
        return out
    metres = (mm.astype(np.float32) / np.float32(1000.0)).astype(np.float32)
    none = mm == 0
    kinds = np.array([np.nan, np.inf, 0.0, -0.25], np.float32)
    pattern = kinds[(np.arange(mm.size).reshape(mm.shape) + index) % 4]
    metres[none] = pattern[none]
    metres[hole] = np.nan
    return metres


@dataclass(frozen=True)
class Message:
    stream: Stream
    ms: int
    array: np.ndarray  # what the message carries, in its encoding's channel order
    raw: Raw

    @property
    def fields(self) -> ImageFields:
        r = self.raw
        return ImageFields(
            r.encoding, r.height, r.width, r.step, r.data, r.is_bigendian, stamp_s(self.ms)
        )


def stamp_s(ms: int) -> float:
    # as the node and the bag reader read a header stamp: sec + nanosec * 1e-9
    return ms // 1000 + (ms % 1000) * 1_000_000 * 1e-9


def _raw(array: np.ndarray, encoding: str) -> Raw:
    arr = np.ascontiguousarray(array)
    h, w = arr.shape[:2]
    little = arr.astype(arr.dtype.newbyteorder("<"))
    return Raw(encoding, h, w, arr.strides[0], little.tobytes())


def recording(encoding: str) -> list[Message]:
    """The messages in the order a driver sends them: depth, then colour, 100 ms apart."""
    out: list[Message] = []
    for i, scene in enumerate(scenes()):
        ms = START_MS[encoding] + 100 * i
        depth = depth_variant(scene.depth_mm, encoding, i)
        out.append(Message("depth", ms, depth, _raw(depth, encoding)))
        if scene.dropped:
            continue
        colour, enc = scene.rgb, scene.color_encoding
        if enc == "bgr8":
            colour = colour[:, :, ::-1]
        if scene.fault == "encoding":
            colour, enc = np.ascontiguousarray(colour[:, :, 1]), "mono8"
        elif scene.fault == "size":
            colour = np.ascontiguousarray(colour[::2, ::2])
        out.append(Message("color", ms, colour, _raw(colour, enc)))
    return out


#: frame number -> (linear, angular, source, reason)
Commands = dict[int, tuple[float, float, str, str]]


def frame_number(ms: int, encoding: str) -> int:
    number, rest = divmod(ms - START_MS[encoding], 100)
    assert rest == 0, ms
    return number


def commands_of(stamped: Iterator[tuple[float, Any]], encoding: str) -> Commands:
    out: Commands = {}
    for stamp, (lin, ang, source, reason) in stamped:
        n = frame_number(round(stamp * 1000), encoding)
        assert n not in out, f"two commands for frame {n}"
        out[n] = (float(lin), float(ang), str(source), str(reason))
    return out


# --------------------------------------------------------------------------- the ways


def by_api(messages: list[Message], config: VinenavConfig, model: Path) -> Commands:
    """(c) The codec, the pairer (the nodes' slop), Planner.step."""
    planner = vinenav.create_planner(config, model=model)
    pairer = Pairer(RosConfig().pair_slop_s, on_out_of_order="fault")
    out = []
    for m in messages:
        try:
            if m.stream == "depth":
                image = depth_from_image(m.fields, config.camera.max_depth_mm)
            else:
                image = rgb_from_image(m.fields)
        except ImageError as exc:  # a message the codec refuses: a stop, saying why
            out.append((m.fields.stamp_s, (0.0, 0.0, "stop", str(exc))))
            continue
        pair = pairer.push(m.stream, m.fields.stamp_s, image)
        if pair is None:
            continue
        assert not pair.error, pair.error
        cmd = planner.step(pair.depth, pair.rgb, stamp_s=pair.stamp_s)  # type: ignore[arg-type]
        out.append(
            (pair.stamp_s, (cmd.linear_m_s, cmd.angular_rad_s, cmd.source.value, cmd.reason))
        )
    return commands_of(iter(out), messages[0].raw.encoding)


def write_bag(path: Path, family: str, messages: list[Message]) -> None:
    """The messages as a rosbag2, built by vinenav.io.bags.image_message."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.typesys import Stores, get_typestore

    from vinenav.io.bags import BagFamily, image_message

    ts = get_typestore(Stores.ROS2_JAZZY)
    plugin = StoragePlugin.MCAP if family == "mcap" else StoragePlugin.SQLITE3
    with Writer(path, version=9, storage_plugin=plugin) as writer:
        conns = {
            stream: writer.add_connection(topic, "sensor_msgs/msg/Image", typestore=ts)
            for stream, topic in (("depth", DEPTH_TOPIC), ("color", COLOR_TOPIC))
        }
        for m in messages:
            stamp = stamp_s(m.ms)
            msg = image_message(ts, BagFamily(family), m.array, m.raw.encoding, stamp)
            assert bytes(msg.data) == m.raw.data and msg.step == m.raw.step  # the same fields
            writer.write(conns[m.stream], m.ms * 1_000_000, ts.serialize_cdr(msg, msg.__msgtype__))


def by_replay(messages: list[Message], family: str, model: Path, tmp: Path) -> Commands:
    """(b) ``vinenav replay`` on a bag of the messages: values from its commands bag,
    sources and reasons from its CSV (whose values, to 6 decimals, must match)."""
    from vinenav.io.bags import read_commands_bag
    from vinenav.io.commands import read_commands_csv

    bag, out = tmp / f"recording_{family}", tmp / f"replay_{family}"
    write_bag(bag, family, messages)
    assert main(["replay", str(bag), "--out", str(out), "--no-video", "--model", str(model)]) == 0
    rows = read_commands_csv(out / "commands.csv")
    values = read_commands_bag(out / "commands")
    assert len(rows) == len(values)
    for row, (stamp, lin, ang) in zip(rows, values, strict=True):
        assert round(row.stamp * 1000) == round(stamp * 1000)
        assert (row.linear, row.angular) == pytest.approx((lin, ang), abs=1e-6)
    stamped = (
        (s, (lin, ang, r.source, r.reason)) for (s, lin, ang), r in zip(values, rows, strict=True)
    )
    return commands_of(stamped, messages[0].raw.encoding)


def by_simulator(messages: list[Message], config: VinenavConfig, model: Path) -> Commands:
    """(d) The simulator's sensor layer, noise-free, then the drive loop."""
    from gymnasium import spaces

    from vinenav.io.drive import drive
    from vinenav.sim.sensor import SensorConfig
    from vinenav.sim.wrappers import SensorModel

    quiet = SensorConfig(
        depth_noise_at_2m=0.0,
        invalid_share=0.0,
        min_depth_m=0.0,
        exposure_sd_stops=0.0,
        white_balance_sd=0.0,
        rgb_noise_sd=0.0,
    )
    sensor = SensorModel(quiet, config.camera.max_depth_mm)
    render_space = spaces.Dict(
        {
            "rgb": spaces.Box(0, 255, (H, W, 3), np.uint8),
            "depth": spaces.Box(0.0, np.inf, (H, W), np.float32),
        }
    )
    rng = np.random.default_rng(0)
    sensor.reset(rng, render_space)
    colours = {m.ms: m for m in messages if m.stream == "color"}
    frames = []
    for m in messages:
        if m.stream != "depth" or m.ms not in colours:
            continue  # the simulator renders both or neither
        assert m.array.dtype == np.float32  # metres, as the simulator renders
        c = colours[m.ms]
        if c.array.shape != (H, W, 3):
            continue  # a refused colour message: the simulator never gives one
        rgb = c.array[:, :, ::-1] if c.raw.encoding == "bgr8" else c.array
        frames.append(Frame(stamp_s(m.ms), sensor.depth(m.array, rng), sensor.rgb(rgb, rng)))
    out = []

    def record(frame: Frame, cmd: Any) -> None:
        out.append(
            (frame.stamp_s, (cmd.linear_m_s, cmd.angular_rad_s, cmd.source.value, cmd.reason))
        )

    drive(frames, vinenav.create_planner(config, model=model), record)
    return commands_of(iter(out), "32FC1")


def by_node(driver: Any, messages: list[Message]) -> Commands:
    """(a) Publishes each frame's messages and waits for the node's answer to it."""
    out = []
    for m in messages:
        driver.send(m.stream, m.raw, m.ms)
        if m.stream == "color":  # a pair is complete: its answer before the next frame
            state = driver.state_for(m.ms)
            cmd = driver.cmd_for(m.ms)
            assert (cmd.twist.linear.x, cmd.twist.angular.z) == (state["linear"], state["angular"])
            row = (cmd.twist.linear.x, cmd.twist.angular.z, state["source"], state["reason"])
            out.append((state["stamp"], row))
    # the dropped frame's depth: no answer ever (it had none in time to be paired)
    driver.spin_until(lambda: False, 0.3)
    encoding = messages[0].raw.encoding
    stamped = [
        (s["stamp"], (s["linear"], s["angular"], s["source"], s["reason"]))
        for s in driver.states
        if s["stamp"] is not None
        and START_MS[encoding] <= round(s["stamp"] * 1000) < START_MS[encoding] + 10_000
    ]
    got = commands_of(iter(stamped), encoding)
    assert got == commands_of(iter(out), encoding)
    return got


# --------------------------------------------------------------------------- the tests


@pytest.fixture(scope="module")
def model(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return tiny_model(tmp_path_factory.mktemp("agree_model"))


@pytest.fixture(scope="module")
def config(model: Path) -> VinenavConfig:
    cfg = VinenavConfig()
    return replace(cfg, planner=replace(cfg.planner, model=str(model)))


@pytest.fixture(scope="module")
def expected(config: VinenavConfig, model: Path) -> dict[str, Commands]:
    """The Python API's commands, per variant: what every other way must give."""
    return {enc: by_api(recording(enc), config, model) for enc in START_MS}


def test_the_recording_is_what_it_claims() -> None:
    """Both variants carry the readings described and mean the same depth."""
    u16, f32 = recording("16UC1"), recording("32FC1")
    assert len(u16) == len(f32) == 2 * len(scenes()) - 1  # one colour message dropped
    readings = np.concatenate([m.array.ravel() for m in u16 if m.stream == "depth"])
    assert readings.max() == 65535 and (readings > MAX_MM).sum() > 1000 and (readings == 0).any()
    metres = np.concatenate([m.array.ravel() for m in f32 if m.stream == "depth"])
    for has in (
        np.isnan,
        np.isposinf,
        lambda a: a == 0,
        lambda a: a < 0,
        lambda a: a > MAX_MM / 1000,
    ):
        assert has(metres).any()
    assert {m.raw.encoding for m in u16 if m.stream == "color"} == {"rgb8", "bgr8", "mono8"}
    for a, b in zip(u16, f32, strict=True):
        if a.stream == "depth":
            assert np.array_equal(
                depth_from_image(a.fields, MAX_MM), depth_from_image(b.fields, MAX_MM)
            )


@pytest.mark.parametrize("encoding", list(START_MS))
def test_api_commands_are_the_hand_worked_ones(
    expected: dict[str, Commands], encoding: str
) -> None:
    got = expected[encoding]
    for n, scene in enumerate(scenes()):
        if scene.dropped:
            assert n not in got, scene.name
            continue
        lin, ang, source, reason = got[n]
        assert source == scene.source, (scene.name, got[n])
        if scene.command is not None:
            assert (lin, ang) == scene.command, scene.name
        if scene.turn_sign:
            assert np.sign(ang) == scene.turn_sign, scene.name
    by_name = {s.name: got.get(n) for n, s in enumerate(scenes())}
    assert by_name["colour mono8"] == (
        0.0,
        0.0,
        "stop",
        "colour image: encoding 'mono8' is not supported (rgb8, bgr8, rgba8, bgra8)",
    )
    assert by_name["colour half size"] == (
        0.0,
        0.0,
        "stop",
        f"bad frame: RGB frame ({H // 2} x {W // 2}) and depth frame ({H} x {W}) differ in size",
    )
    reasons = {got[n][3] for n in got}
    assert "no valid depth; cnn left 1.00" in reasons and "obstacle" in reasons
    assert any(r.startswith("no valid depth; cnn right 0.3") and "below 0.60" in r for r in reasons)


def test_16uc1_and_32fc1_give_the_same_commands(expected: dict[str, Commands]) -> None:
    assert expected["16UC1"] == expected["32FC1"]


@pytest.mark.parametrize(("encoding", "family"), [("16UC1", "mcap"), ("32FC1", "sqlite3")])
def test_replay_agrees(
    expected: dict[str, Commands], model: Path, tmp_path: Path, encoding: str, family: str
) -> None:
    assert by_replay(recording(encoding), family, model, tmp_path) == expected[encoding]


def test_simulator_sensor_path_agrees(
    expected: dict[str, Commands], config: VinenavConfig, model: Path
) -> None:
    got = by_simulator(recording("32FC1"), config, model)
    frames = [n for n, s in enumerate(scenes()) if not (s.dropped or s.fault)]
    assert sorted(got) == frames
    assert got == {n: expected["32FC1"][n] for n in frames}


@pytest.mark.ros2
def test_ros2_node_agrees(
    ros2: Any, expected: dict[str, Commands], model: Path, tmp_path: Path
) -> None:
    from vinenav.ros.params import PARAMS_FILE, from_tree, load_params_file

    # the node runs on its shipped parameter file: the same planner settings as the others
    assert from_tree(load_params_file(PARAMS_FILE)).planner == VinenavConfig()
    overrides = {"planner.model": str(model), "ros.watchdog_timeout_s": 10.0}
    driver = ros2.start_node(tmp_path / "node.log", "vinenav_agree", "/agree", overrides)
    try:
        for encoding in START_MS:  # one node, the 16UC1 recording and then the 32FC1 one
            assert by_node(driver, recording(encoding)) == expected[encoding]
    finally:
        driver.close()
