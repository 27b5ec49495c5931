"""Block worlds: the lanes side by side, the fenced headlands, the simulated wheel odometry,
the rows-done oracle, the Gymnasium id, and a short MuJoCo block run that completes its
turn with the block follower (the row end from the planner's depth, never the truth)."""

from __future__ import annotations

import math
import warnings
from dataclasses import replace

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from vinenav.core.block import BlockFollower
from vinenav.core.settings import VinenavConfig
from vinenav.errors import ConfigError
from vinenav.factory import create_planner
from vinenav.sim.block import block_summary, expected_rows, format_block_summary, simulate_block
from vinenav.sim.config import OdometryConfig, SimBlockConfig, SimConfig
from vinenav.sim.odometry import WheelOdometry
from vinenav.sim.robot import Pose2D
from vinenav.sim.vineyard import generate
from vinenav.sim.wrappers import make_block_env

pytestmark = pytest.mark.sim

TINY_BLOCK = SimConfig(
    row_length_m=8.0, image_scale=0.1, rows_per_side=1, block=SimBlockConfig(rows=2)
)


def test_a_block_puts_the_lanes_beside_the_first_and_fences_the_headlands() -> None:
    vy = generate("dormant", 3, length_m=10.0, rows_per_side=1, lanes=3, side=-1, headland_m=5.0)
    s = vy.spacing_m
    # one row each side of lane 0, then the rows of lanes 1 and 2 to the right
    assert vy.row_offsets() == pytest.approx([0.5 * s, -0.5 * s, -1.5 * s, -2.5 * s])
    x = 4.0
    assert vy.lane_of(x, float(vy.centerline_y(x)) - 2 * s) == (2, pytest.approx(0.0, abs=1e-9))
    assert vy.lane_of(x, float(vy.centerline_y(x)) - s + 0.3)[0] == 1
    fence = vy.circles[np.isclose(vy.circles[:, 0], 15.0)]
    assert len(fence) > 10 and np.all(vy.circle_kind[np.isclose(vy.circles[:, 0], 15.0)] == 2)
    assert np.isclose(vy.circles[:, 0], -5.0).sum() == len(fence)


def test_one_lane_is_the_vineyard_it_always_was() -> None:
    a = generate("full_canopy", 7, length_m=10.0)
    b = generate("full_canopy", 7, length_m=10.0, lanes=1, headland_m=0.0)
    assert a.xml == b.xml and np.array_equal(a.circles, b.circles)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"lanes": 0}, r"^a block has 1-200 lanes, got 0$"),
        ({"side": 2}, r"^side must be 1 \(left\) or -1 \(right\), got 2$"),
        ({"headland_m": 1.0}, r"^headland must be 0 \(open\) or 2-50 m, got 1.0$"),
    ],
)
def test_bad_block_geometry_is_refused(kwargs: dict[str, object], message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        generate("full_canopy", 0, length_m=10.0, **kwargs)  # type: ignore[arg-type]


def test_perfect_odometry_is_the_truth_and_drifting_odometry_drifts() -> None:
    start = Pose2D(1.0, 2.0, 0.5)
    exact = WheelOdometry(OdometryConfig(0.0, 0.0, 0.0, 0.0, 0.0), start, 0)
    for _ in range(50):
        exact.step(1.0, 0.2, 0.1)
    # 5 s at 1 m/s and 0.2 rad/s: an arc of radius 5 m through 1 rad
    assert exact.pose.yaw == pytest.approx(1.5)
    assert exact.pose.x == pytest.approx(1.0 + 5.0 * (math.sin(1.5) - math.sin(0.5)))
    drifting = WheelOdometry(OdometryConfig(scale_error_sd=0.05), start, 0)
    for _ in range(50):
        drifting.step(1.0, 0.0, 0.1)
    assert drifting.pose.x - 1.0 == pytest.approx(5.0 * drifting.scale * math.cos(0.5), rel=0.2)
    assert drifting.pose != exact.pose
    # standing still, the odometry stands still (no noise integrated)
    before = drifting.pose
    drifting.step(0.0, 0.0, 0.1)
    assert drifting.pose == before


@pytest.mark.parametrize(
    ("kwargs", "error", "message"),
    [
        ({"rows": 0}, ValueError, r"^a block env needs at least 1 row, got 0$"),
        ({"skip": 0}, ConfigError, r"^block\.skip: 0 is below the minimum 1$"),
        ({"first": "up"}, ConfigError, r"^block\.first: 'up' is not one of 'left', 'right'$"),
        ({"headland_m": 1.0}, ConfigError, r"^block\.headland_m: 1\.0 is below the minimum 2\.0$"),
    ],
)
def test_bad_block_env_arguments_are_refused(
    kwargs: dict[str, object], error: type[Exception], message: str
) -> None:
    with pytest.raises(error, match=message):
        make_block_env(SimConfig(image_scale=0.1), **kwargs)  # type: ignore[arg-type]


def test_the_block_env_passes_the_checker_and_observes_the_odometry() -> None:
    import vinenav.sim  # noqa: F401  (registers the ids)

    env = gymnasium.make("vinenav/VineyardBlock-v0", config=TINY_BLOCK, rows=2)
    try:
        obs, info = env.reset(seed=1)
        assert obs["odom"].shape == (3,) and obs["odom"].dtype == np.float64
        assert tuple(obs["odom"]) == pytest.approx(info["pose"])  # the odometry starts true
        assert info["rows_done"] == [] and info["lane"] == 0
        with warnings.catch_warnings(record=True):
            warnings.simplefilter("always")
            check_env(env.unwrapped, skip_render_check=True)
    finally:
        env.close()


def test_expected_order_and_the_summary_of_nothing() -> None:
    assert expected_rows(4, 2) == [0, 2, 4, 6]
    total = block_summary([])
    assert total["episodes"] == 0 and total["turn_time_median_s"] is None


def test_the_summary_lines_without_and_with_settled_rows() -> None:
    """Rows too short to settle have no lateral RMS: '-' (not 'max None'); else both."""
    figures = {
        "total": block_summary([]),
        "block": {"rows": 2, "skip": 1, "first": "left", "headland_m": 5.0},
        "vineyard": "full_canopy",
        "sunlight_share": 0.0,
        "wall_s": 1.5,
    }
    line = format_block_summary(figures).splitlines()[2]
    assert line == "turn time median -, row lateral RMS median -, outcomes {}; wall 1.5 s"
    figures["total"] = {
        **figures["total"],
        "turn_time_median_s": 17.84,
        "row_lateral_rms_median_m": 0.0512,
        "row_lateral_rms_max_m": 0.1,
    }
    line = format_block_summary(figures).splitlines()[2]
    assert line == (
        "turn time median 17.8 s, row lateral RMS median 0.051 m (max 0.100 m), outcomes {}; "
        "wall 1.5 s"
    )


def _short_block(
    rows: int, row_length_m: float, image_scale: float
) -> tuple[BlockFollower, SimConfig]:
    """A depth-only follower and a world of ``rows`` short rows, the block keys agreeing."""
    cfg = VinenavConfig()
    cfg = replace(cfg, block=replace(cfg.block, rows=rows))
    sim = SimConfig(
        row_length_m=row_length_m,
        image_scale=image_scale,
        rows_per_side=1,
        block=SimBlockConfig(rows=rows),
        camera=cfg.camera,
    )
    return BlockFollower(create_planner(cfg, on_missing_model="depth")), sim


def test_a_short_block_drives_both_rows_through_one_turn() -> None:
    follower, sim = _short_block(2, 10.0, 0.5)
    run = simulate_block(follower, sim, 1, 3, progress=False)
    t, per = run.figures["total"], run.figures["per_episode"][0]
    assert per["outcome"] == "block_done"
    assert per["rows_done"] == [0, 1] and per["rows_in_order"] == 2
    assert per["turns_succeeded"] == 1 and per["collisions"] == 0
    assert t["turns_share"] == 1.0 and t["reasoned_stops"] == 0
    assert 5.0 < per["turn_time_s"][0] < 60.0
    assert [r["lane"] for r in per["rows"]] == [0, 1]
    phases = set(run.logs[0].phases)
    # the world ends the episode once the last row is left (before the follower's "done")
    assert {"follow_row", "row_end", "exit", "turn", "enter"} <= phases


def test_block_episodes_cycle_through_the_given_vineyards() -> None:
    follower, sim = _short_block(1, 5.0, 0.25)
    run = simulate_block(
        follower, sim, 3, 5, progress=False, vineyards=("dormant", "sparse_gravel")
    )
    per = run.figures["per_episode"]
    assert [p["vineyard"] for p in per] == ["dormant", "sparse_gravel", "dormant"]
    assert run.figures["vineyard"] == ["dormant", "sparse_gravel"]
    by = run.figures["total"]["by_vineyard"]
    assert sorted(by) == ["dormant", "sparse_gravel"]
    assert (by["dormant"]["episodes"], by["sparse_gravel"]["episodes"]) == (2, 1)
    assert by["dormant"]["rows_expected"] == 2 and by["sparse_gravel"]["rows_expected"] == 1
    lines = format_block_summary(run.figures).splitlines()
    assert any(line.startswith("  dormant: blocks ") for line in lines)
    assert block_summary(per[:1])["by_vineyard"] is None  # one preset: nothing to break down


def test_a_see_through_block_hands_the_next_row_over_lined_up() -> None:
    # sparse_gravel: the canopy's row ends are see-through; handed over at an angle, the
    # planner's window could lie in the canopy beside the lane (it drove into it).
    follower, sim = _short_block(2, 10.0, 0.5)
    run = simulate_block(follower, sim, 1, 4, progress=False, vineyards=("sparse_gravel",))
    per = run.figures["per_episode"][0]
    assert per["outcome"] == "block_done" and per["rows_done"] == [0, 1]
    assert per["collisions"] == 0 and per["stop_reason"] is None
    log = run.logs[0]
    entering = [i for i, p in enumerate(log.phases) if p == "enter"]
    assert entering
    # The follower steered the entrance itself (odometry) ...
    assert all(log.sources[i] == "odometry" for i in entering)
    # ... and gave the row to the planner with the robot heading along it (the truth; the
    # follower's own test is on drifting odometry: 0.12 rad plus the drift).
    handed = entering[-1] + 1
    assert log.phases[handed] == "follow_row"
    assert abs(log.column("heading")[handed]) < 0.2
    assert abs(log.column("lateral")[handed]) < 0.3
