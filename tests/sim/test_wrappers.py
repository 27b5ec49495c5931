"""Each wrapper and sensor layer alone, with hand-worked values; then the default composition."""

from __future__ import annotations

import numpy as np
import pytest
from gymnasium import spaces

from vinenav.core.types import Command, Source
from vinenav.sim.config import SimConfig
from vinenav.sim.env import STALLED, TIMEOUT, VineyardEnv
from vinenav.sim.evaluate import episode_metrics
from vinenav.sim.sensor import SensorConfig
from vinenav.sim.wrappers import (
    EpisodeRecorder,
    SensorModel,
    StallLimit,
    Sunlight,
    TimeLimit,
    make_env,
)

pytestmark = pytest.mark.sim

# 64 x 48 px renders (0.1 of 640 x 480), an 8 m row, no obstacle.
TINY = SimConfig(row_length_m=8.0, image_scale=0.1, rows_per_side=1)
POSE = {"pose": (2.0, 0.0, 0.0)}
STOP = Command.stop("test")
PERFECT = SensorConfig(
    depth_noise_at_2m=0.0,
    invalid_share=0.0,
    exposure_sd_stops=0.0,
    white_balance_sd=0.0,
    rgb_noise_sd=0.0,
)


def _space(h: int, w: int) -> spaces.Dict:
    return spaces.Dict(
        {
            "rgb": spaces.Box(0, 255, (h, w, 3), np.uint8),
            "depth": spaces.Box(0.0, np.inf, (h, w), np.float32),
        }
    )


# --- SensorModel --------------------------------------------------------------------------
def test_a_perfect_sensor_only_converts_metres_to_millimetres() -> None:
    layer = SensorModel(PERFECT, max_depth_mm=8000)
    space = layer.observation_space(_space(1, 5))
    assert space["depth"].dtype == np.uint16 and space["depth"].high.max() == 8000
    assert space["rgb"] == _space(1, 5)["rgb"]
    rng = np.random.default_rng(0)
    layer.reset(rng, _space(1, 5))
    depth_m = np.array([[0.2, 1.5, 7.9996, 9.0, np.inf]], np.float32)
    # Nearer than 0.3 m, beyond 8000 mm and nothing hit read 0; 7999.6 mm rounds to 8000.
    assert layer.depth(depth_m, rng).tolist() == [[0, 1500, 8000, 0, 0]]
    # Exposure 2^0 = 1 and white balance 1: the colours stay as rendered.
    rgb = np.arange(15, dtype=np.uint8).reshape(1, 5, 3)
    assert np.array_equal(layer.rgb(rgb, rng), rgb)
    assert layer.begin_frame(rng) == {}


def test_depth_noise_grows_to_two_percent_at_two_metres() -> None:
    layer = SensorModel(SensorConfig(invalid_share=0.0), max_depth_mm=8000)
    rng = np.random.default_rng(1)
    layer.reset(rng, _space(100, 100))
    mm = layer.depth(np.full((100, 100), 2.0, np.float32), rng).astype(np.float64)
    # sigma = k z^2 with k = 0.02 / 2: 0.01 x 4 = 0.04 m = 40 mm (10 000 draws: +- 1 %).
    assert mm.std() == pytest.approx(40.0, rel=0.05)
    assert mm.mean() == pytest.approx(2000.0, abs=2.0)


def test_every_pixel_invalid_and_the_reset_order_are_checked() -> None:
    layer = SensorModel(SensorConfig(invalid_share=1.0), max_depth_mm=8000)
    with pytest.raises(RuntimeError, match=r"SensorModel: reset\(\) before the first frame"):
        layer.rgb(np.zeros((2, 2, 3), np.uint8), np.random.default_rng(0))
    rng = np.random.default_rng(2)
    layer.reset(rng, _space(4, 4))
    assert layer.depth(np.full((4, 4), 2.0, np.float32), rng).max() == 0


# --- Sunlight -----------------------------------------------------------------------------
def test_sunlight_bursts_alternate_when_entering_and_leaving_are_certain() -> None:
    # Share 0.5 with bursts of 1 frame: p_leave = 1 and p_enter = 0.5 x 1 / 0.5 = 1.
    sun = Sunlight(SensorConfig(sunlight_share=0.5, sunlight_burst_frames=1.0))
    rng = np.random.default_rng(3)
    sun.reset(rng, _space(4, 4))
    assert [sun.begin_frame(rng)["sunlight"] for _ in range(4)] == [True, False, True, False]


def test_a_washed_frame_loses_its_depth_and_gets_glare() -> None:
    cfg = SensorConfig(sunlight_share=0.5, sunlight_burst_frames=1.0, sunlight_region_share=0.0)
    sun = Sunlight(cfg)
    rng = np.random.default_rng(4)
    sun.reset(rng, _space(60, 80))
    assert sun.begin_frame(rng) == {"sunlight": True}
    depth = sun.depth(np.full((60, 80), 2000, np.uint16), rng)
    assert np.count_nonzero(depth) / depth.size < 0.05  # whole frame: about 3 % survive
    rgb = np.full((60, 80, 3), 100, np.uint8)
    assert sun.rgb(rgb, rng).mean() > 100  # the glare only brightens
    assert sun.begin_frame(rng) == {"sunlight": False}
    shade = np.full((60, 80), 2000, np.uint16)
    assert sun.depth(shade, rng) is shade and sun.rgb(rgb, rng) is rgb


def test_no_sunlight_never_washes() -> None:
    sun = Sunlight(SensorConfig(sunlight_share=0.0))
    rng = np.random.default_rng(5)
    sun.reset(rng, _space(4, 4))
    assert not any(sun.begin_frame(rng)["sunlight"] for _ in range(200))


# --- the limits ---------------------------------------------------------------------------
def test_standing_still_for_the_stall_time_truncates() -> None:
    with pytest.raises(ValueError, match=r"stall_s must be positive, got 0"):
        StallLimit(VineyardEnv(TINY), 0)
    with StallLimit(VineyardEnv(TINY), stall_s=0.5) as env:
        env.reset(seed=0, options=POSE)
        # Four stops: 0.4 s still; the fifth reaches 0.5 s.
        for _ in range(4):
            *_, terminated, truncated, info = env.step(STOP)
            assert not (terminated or truncated) and info["outcome"] == ""
        *_, terminated, truncated, info = env.step(STOP)
        assert (terminated, truncated, info["outcome"]) == (False, True, STALLED)
        assert info["still_s"] == pytest.approx(0.5)
        with pytest.raises(RuntimeError, match=r"the episode is over \(or never started\)"):
            env.step(STOP)


def test_the_time_limit_counts_simulated_seconds() -> None:
    with pytest.raises(ValueError, match=r"limit_s must be positive, got -1"):
        TimeLimit(VineyardEnv(TINY), -1)
    slow = Command(0.2, 0.0, Source.DEPTH, "test")
    with TimeLimit(VineyardEnv(TINY), 0.3) as env:
        env.reset(seed=0, options=POSE)
        results = [env.step(slow) for _ in range(3)]
        assert [r[3] for r in results] == [False, False, True]
        assert results[-1][4]["outcome"] == TIMEOUT
    # A function of the row length: 8 m / 20 = 0.4 s, four steps.
    with TimeLimit(VineyardEnv(TINY), lambda length_m: length_m / 20) as env:
        env.reset(seed=0, options=POSE)
        assert env.episode_limit_s == pytest.approx(0.4)
        truncated = [env.step(slow)[3] for _ in range(4)]
        assert truncated == [False, False, False, True]


def test_a_stall_comes_before_a_timeout_on_the_same_step() -> None:
    with TimeLimit(StallLimit(VineyardEnv(TINY), 0.3), 0.3) as env:
        env.reset(seed=0, options=POSE)
        outcomes = [env.step(STOP)[4]["outcome"] for _ in range(3)]
    assert outcomes == ["", "", STALLED]


# --- the recorder -------------------------------------------------------------------------
def test_the_recorder_keeps_each_step_and_the_final_pose() -> None:
    with EpisodeRecorder(TimeLimit(VineyardEnv(TINY), 0.3), frame_every=2) as env:
        env.reset(seed=4, options=POSE)
        for i in range(3):
            env.step(Command(0.0, 0.0, Source.DEPTH, f"step {i}", elapsed_s=0.002))
        (log,) = env.episodes
        assert (log.index, log.seed, log.vineyard, log.length_m, log.obstacle) == (
            0,
            4,
            "full_canopy",
            8.0,
            "",
        )
        # Three planned frames at t = 0, 0.1, 0.2 s, then the final pose at 0.3 s.
        assert log.column("t") == pytest.approx([0.0, 0.1, 0.2, 0.3])
        assert log.column("x").tolist() == [2.0] * 4  # zero speed: it stays put
        assert log.column("elapsed").tolist() == [0.002, 0.002, 0.002, 0.0]
        assert log.sources == ["depth"] * 3 and log.reasons == ["step 0", "step 1", "step 2"]
        assert (log.outcome, log.collision, log.min_obstacle_gap_m) == (TIMEOUT, None, None)
        # Steps 0 and 2 kept a picture: colour | depth (64 + 64) x 48 at 2/5 size.
        assert [f.shape for f in log.frames] == [(19, 51, 3), (19, 51, 3)]
        m = episode_metrics(log)
        assert (m["frames"], m["distance_m"], m["planner_rate_hz"]) == (3, 0.0, 500.0)
        env.reset(options=POSE)  # the next episode continues the generator
        assert (env.episodes[1].index, env.episodes[1].seed) == (1, None)


def test_a_gymnasium_action_is_recorded_as_a_command() -> None:
    with EpisodeRecorder(VineyardEnv(TINY)) as env:
        env.reset(seed=0, options=POSE)
        env.step(np.array([0.5, -0.25], np.float32))
        log = env.episodes[0]
        assert (log.column("linear")[0], log.column("angular")[0]) == (0.5, -0.25)
        assert log.sources == ["stop"] and log.reasons == ["action"]
        with pytest.raises(ValueError, match=r"an action is a Command or \[linear_m_s, angular"):
            env.step(np.zeros(3))


# --- the default composition --------------------------------------------------------------
def test_make_env_is_sensor_sunlight_stall_and_timeout() -> None:
    cfg = SimConfig(row_length_m=8.0, image_scale=0.1, stall_s=2.0, max_time_s=30.0)
    env = make_env(cfg)
    assert isinstance(env, TimeLimit) and env.limit_s == cfg.timeout_s
    stall = env.env
    assert isinstance(stall, StallLimit) and stall.stall_s == 2.0
    base = env.unwrapped
    assert isinstance(base, VineyardEnv)
    assert [type(s) for s in base.sensors] == [SensorModel, Sunlight]
    depth = env.observation_space["depth"]  # type: ignore[index]
    assert (depth.shape, depth.dtype, int(depth.high.max())) == ((48, 64), np.uint16, 8000)
    obs, info = env.reset(seed=0)
    assert obs["depth"].dtype == np.uint16 and info["sunlight"] is False
    env.close()
