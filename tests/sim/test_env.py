"""The environment (as the default composition drives it) in short closed-loop episodes with
the real planner."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from vinenav.core.camera import CameraConfig, CameraMount
from vinenav.core.planner import Planner
from vinenav.core.settings import PlannerConfig, VinenavConfig
from vinenav.core.types import Command, Source
from vinenav.sim.config import SimConfig
from vinenav.sim.env import COLLISION, OBSTACLE_STOP, ROW_END, VineyardEnv
from vinenav.sim.evaluate import episode_metrics, run_episode
from vinenav.sim.robot import Pose2D
from vinenav.sim.wrappers import make_env

pytestmark = pytest.mark.sim

SMALL = SimConfig(row_length_m=8.0, image_scale=0.5, rows_per_side=1)
DEPTH_ONLY = VinenavConfig(planner=PlannerConfig(mode="depth", model="none"))


def test_reset_gives_observation_and_ground_truth() -> None:
    with make_env(SMALL) as env:
        obs, info = env.reset(seed=1, options={"pose": (2.0, 0.1, 0.05)})
        assert obs["rgb"].shape == (240, 320, 3) and obs["rgb"].dtype == np.uint8
        assert obs["depth"].shape == (240, 320) and obs["depth"].dtype == np.uint16
        assert obs["depth"].max() <= 8000
        assert info["pose"] == (2.0, 0.1, 0.05)
        assert info["distance_to_row_end_m"] == pytest.approx(6.0)
        assert info["collision"] is None
        # A stop command leaves the robot where it is.
        _, reward, terminated, truncated, info = env.step(Command.stop("test"))
        assert info["pose"] == (2.0, 0.1, 0.05)
        assert reward == 0.0 and not terminated and not truncated
        assert info["time_s"] == pytest.approx(0.1)


def test_same_seed_same_episode() -> None:
    runs = []
    for _ in range(2):
        with make_env(SMALL) as env:
            obs, info = env.reset(seed=42)
            obs, *_, info = env.step(Command(0.5, 0.1, Source.DEPTH, "test"))
            runs.append((obs["rgb"].tobytes(), obs["depth"].tobytes(), info["pose"]))
    assert runs[0] == runs[1]
    with make_env(SMALL) as env:
        obs, _ = env.reset(seed=43)
        assert obs["depth"].tobytes() != runs[0][1]


def test_short_closed_loop_episode_completes_the_row() -> None:
    with make_env(SMALL) as env:
        log = run_episode(env, Planner(DEPTH_ONLY), seed=3)
    m = episode_metrics(log)
    assert m["outcome"] == ROW_END
    assert m["collisions"] == 0
    assert m["distance_to_row_end_m"] <= SMALL.row_end_margin_m
    assert m["lateral_max_m"] < 0.6
    assert m["source_share"]["depth"] > 0.8


def test_driving_into_the_canopy_is_a_collision() -> None:
    with make_env(SMALL) as env:
        env.reset(seed=5, options={"pose": (3.0, 0.0, 0.0)})
        turn_left = Command(1.0, 1.5, Source.DEPTH, "into the left row")
        for _ in range(40):
            *_, terminated, truncated, info = env.step(turn_left)
            if terminated or truncated:
                break
        assert info["outcome"] == COLLISION
        assert info["collision"] in ("canopy", "trunk", "post")
        assert info["lateral_offset_m"] > 0.3  # it hit the row on the left (REP 103)
        with pytest.raises(
            RuntimeError, match=r"the episode is over \(or never started\): call reset"
        ):
            env.step(turn_left)


def test_obstacle_in_the_lane_stops_the_robot_before_it() -> None:
    cfg = SimConfig(
        row_length_m=10.0,
        image_scale=0.5,
        rows_per_side=1,
        obstacle="person",
        start_heading_deg=5.0,
    )
    with make_env(cfg) as env:
        log = run_episode(env, Planner(DEPTH_ONLY), seed=7)
    m = episode_metrics(log)
    assert m["outcome"] == OBSTACLE_STOP
    assert m["collisions"] == 0
    assert 0.0 < m["min_obstacle_distance_m"] < 1.0
    assert m["source_share"]["obstacle"] > 0.0


def test_reset_options_are_checked() -> None:
    env = make_env(SMALL)
    with pytest.raises(RuntimeError, match="call reset"):
        env.step(Command.stop("not started"))
    with pytest.raises(
        ValueError, match=r"unknown reset option 'speed' \(known: obstacle, pose, vineyard\)"
    ):
        env.reset(seed=0, options={"speed": 3})
    env.close()


def test_start_poses_stay_within_the_configured_ranges() -> None:
    cfg = SimConfig(row_length_m=6.0, image_scale=0.1, rows_per_side=1)
    with make_env(cfg) as env:
        for seed in range(4):
            _, info = env.reset(seed=seed)
            assert abs(info["lateral_offset_m"]) <= 0.4 + 1e-9
            assert abs(info["heading_error_rad"]) <= math.radians(15) + 1e-9
            assert info["pose"][0] == 1.0


def test_the_camera_sits_where_the_config_mounts_it() -> None:
    # SimConfig.camera.mount is the one mount (the planner's obstacle check and lane term read
    # the same field): yaw 90 deg, so "forward" is +y and "left" is -x.
    mount = CameraMount(height_m=0.6, pitch_deg=-5.0, roll_deg=10.0, forward_m=0.3, lateral_m=0.1)
    cfg = dataclasses.replace(SMALL, camera=CameraConfig(mount=mount))
    with VineyardEnv(cfg) as env:
        env.reset(seed=1, options={"pose": (2.0, 0.1, 0.0)})
        assert env.vineyard is not None
        pose = env.camera_pose(Pose2D(2.0, 0.1, math.pi / 2))
        ground = env.vineyard.ground_z(pose.x)
    assert (pose.x, pose.y) == pytest.approx((2.0 - 0.1, 0.1 + 0.3))
    assert pose.z == pytest.approx(ground + 0.6)
    assert pose.pitch == pytest.approx(math.radians(-5.0))  # cos(yaw) = 0: the slope adds nothing
    assert pose.roll == pytest.approx(math.radians(10.0))


@pytest.mark.parametrize("end", ["last_row", "stop"])
def test_a_block_ends_as_its_last_row_is_left_or_once_the_robot_stands(end: str) -> None:
    """sim.block.end: 'last_row' ends a 1-row block on the step the robot leaves the row
    (8 m); 'stop' runs on past it (the follower's exit and done) until the robot stands."""
    from vinenav.config import replace_paths
    from vinenav.sim.env import BLOCK_DONE

    cfg = replace_paths(
        SMALL, {"image_scale": 0.1, "block.rows": 1, "block.end": end, "robot.latency_s": 0.0}
    )
    with make_env(cfg) as env:
        env.reset(seed=2)
        vy = env.unwrapped.vineyard  # type: ignore[attr-defined]
        # the same seed, the same vineyard: now from the lane centre 0.5 m into the row
        env.reset(seed=2, options={"pose": (0.5, float(vy.centerline_y(0.5)), 0.0)})
        ahead = Command(1.0, 0.0, Source.STOP, "test")
        terminated, x = False, []
        while not terminated and len(x) < 100:
            _, _, terminated, _, info = env.step(ahead)
            x.append(info["pose"][0])
        if end == "last_row":
            assert (terminated, info["outcome"], info["rows_done"]) == (True, BLOCK_DONE, [0])
            assert x[-2] <= 8.0 < x[-1]  # the step that left the row
            return
        assert not terminated and info["rows_done"] == [0] and x[-1] > 9.0
        _, _, terminated, _, info = env.step(Command.stop("done"))
        assert (terminated, info["outcome"]) == (True, BLOCK_DONE)
