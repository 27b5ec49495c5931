"""Gymnasium's own environment checker on the bare environment and on the default simulator.

``check_env`` asserts the spaces, the reset and step signatures and types, that a seeded
reset and a step are deterministic and that no call returns data shared with an earlier one;
what it only warns about must be exactly the two choices made on purpose (below).
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from vinenav.sim.config import SimConfig
from vinenav.sim.env import VineyardEnv
from vinenav.sim.wrappers import make_env

pytestmark = pytest.mark.sim

TINY = SimConfig(row_length_m=8.0, image_scale=0.1, rows_per_side=1)
# Actions are in m/s and rad/s (REP 103), not normalised to [-1, 1].
UNNORMALISED = "For Box action spaces, we recommend using a symmetric and normalized space"
# The ideal render has no range limit: nothing hit is inf metres.
INFINITE_DEPTH = "A Box observation space maximum value is infinity"
WRAPPED = "is different from the unwrapped version"


def _warnings_of_check(env: object) -> list[str]:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env, skip_render_check=True)  # type: ignore[arg-type]
    return sorted({str(w.message) for w in caught})


def _kinds(messages: list[str]) -> set[str]:
    kinds = {k for k in (UNNORMALISED, INFINITE_DEPTH, WRAPPED) for m in messages if k in m}
    unknown = [
        m for m in messages if not any(k in m for k in (UNNORMALISED, INFINITE_DEPTH, WRAPPED))
    ]
    assert unknown == []
    return kinds


def test_the_bare_environment_passes_the_checker() -> None:
    with VineyardEnv(TINY) as env:
        assert _kinds(_warnings_of_check(env)) == {UNNORMALISED, INFINITE_DEPTH}


def test_the_default_simulator_passes_the_checker() -> None:
    # Depth is uint16 millimetres there, bounded by max_depth_mm: no infinity warning.
    with make_env(TINY) as env:
        assert _kinds(_warnings_of_check(env)) == {UNNORMALISED, WRAPPED}


def test_registered_with_gymnasium_and_renders_what_the_robot_saw() -> None:
    import gymnasium

    import vinenav.sim

    assert vinenav.sim.ENV_ID == "vinenav/VineyardRow-v0"
    with gymnasium.make("vinenav/VineyardRow-v0", config=TINY, render_mode="rgb_array") as env:
        assert env.unwrapped.render_mode == "rgb_array"
        assert env.metadata["render_modes"] == ["rgb_array"]
        assert env.metadata["render_fps"] == TINY.control_rate_hz
        obs, _ = env.reset(seed=3)
        frame = env.render()
        assert frame.dtype == np.uint8 and frame.shape == obs["rgb"].shape
        assert np.array_equal(frame, obs["rgb"])  # the colour image after the sensor layers
        assert frame is not obs["rgb"]  # a copy
        obs, *_ = env.step(np.array([0.5, 0.0], dtype=np.float32))
        assert np.array_equal(env.render(), obs["rgb"])
    # the module:id form imports vinenav.sim itself
    with gymnasium.make("vinenav.sim:vinenav/VineyardRow-v0", config=TINY) as env:
        env.reset(seed=3)
        assert env.unwrapped.render_mode is None and env.render() is None


def test_an_unknown_render_mode_is_refused() -> None:
    with pytest.raises(ValueError, match=r"render_mode 'human' is not supported"):
        VineyardEnv(TINY, render_mode="human")


def test_the_checker_passes_with_its_render_check() -> None:
    """Made through the registry (the checker re-makes it from its spec for each render mode)."""
    import gymnasium

    import vinenav.sim

    with gymnasium.make(vinenav.sim.ENV_ID, config=TINY, render_mode="rgb_array") as env:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            check_env(env.unwrapped)
        assert _kinds(sorted({str(w.message) for w in caught})) == {UNNORMALISED}
