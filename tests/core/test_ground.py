"""Mount self-calibration: the ground plane gives height, pitch and roll; the planner uses it.

Frames are ray cast by :mod:`vinenav.synthetic.scenes` (its pitch is positive DOWN, vinenav's
mount pitch positive UP) with the depth intrinsics, and the planner is told so
(``camera.aligned: false``). The configured mount is the default: 0.45 m, level.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from vinenav.config import ConfigError
from vinenav.core.camera import CameraMount, MountEstimateConfig
from vinenav.core.ground import MountTracker, fit_ground, mount_from_plane, up_vector
from vinenav.core.planner import Planner
from vinenav.core.settings import VinenavConfig
from vinenav.core.types import Source
from vinenav.synthetic.scenes import RowScene, render

BASE = VinenavConfig()
CFG = replace(
    BASE,
    camera=replace(BASE.camera, aligned=False),
    planner=replace(BASE.planner, mode="depth"),
)
NO_ESTIMATE = replace(
    CFG, camera=replace(CFG.camera, mount_estimate=MountEstimateConfig(enabled=False))
)
INTR = CFG.camera.depth
EST = CFG.camera.mount_estimate


def frame(**scene: object) -> np.ndarray:
    """A lane seen from the configured 0.45 m unless ``scene`` says otherwise."""
    values: dict[str, object] = {"camera_height_m": 0.45, "noise_k": 0.01, **scene}
    depth, _ = render(RowScene(**values), INTR, 3)  # type: ignore[arg-type]
    return depth


def test_up_vector_and_plane_round_trip() -> None:
    # Level: up is -y (image rows grow downwards). Pitch up 5 deg: up leans towards -z ... +z
    # component sin 5 = 0.0872; roll 4 deg: x component -sin 4 cos 5 = -0.0695.
    assert np.allclose(up_vector(CameraMount()), [0.0, -1.0, 0.0])
    up = up_vector(CameraMount(pitch_deg=5.0, roll_deg=4.0))
    assert np.allclose(up, [-0.06949, -0.99375, 0.08716], atol=1e-5)
    h, pitch, roll = mount_from_plane(up, 0.4)
    assert (h, round(pitch, 9), round(roll, 9)) == (0.4, 5.0, 4.0)


@pytest.mark.parametrize(
    ("scene", "expected"),
    [
        ({}, (0.45, 0.0, 0.0)),
        ({"camera_height_m": 0.35}, (0.35, 0.0, 0.0)),
        ({"camera_height_m": 0.55}, (0.55, 0.0, 0.0)),
        ({"pitch_deg": 5.0}, (0.45, -5.0, 0.0)),  # tilted down: vinenav pitch -5
        ({"pitch_deg": -5.0}, (0.45, 5.0, 0.0)),
        ({"roll_deg": 4.0}, (0.45, 0.0, 4.0)),
        ({"camera_height_m": 0.35, "pitch_deg": 5.0, "roll_deg": -3.0}, (0.35, -5.0, -3.0)),
    ],
)
def test_fit_finds_the_mount_the_frame_was_rendered_at(
    scene: dict[str, float], expected: tuple[float, float, float]
) -> None:
    fit = fit_ground(frame(**scene), INTR, CameraMount(), EST, np.random.default_rng(0))
    assert not isinstance(fit, str), fit
    # 2 % depth noise at 2 m on a 16 px grid: within 1.5 cm and 0.3 deg.
    assert abs(fit.height_m - expected[0]) < 0.015
    assert abs(fit.pitch_deg - expected[1]) < 0.3
    assert abs(fit.roll_deg - expected[2]) < 0.3
    assert fit.inliers >= EST.min_points


@pytest.mark.parametrize("height_m", [0.8, 1.0])
def test_a_camera_mounted_much_higher_is_found(height_m: float) -> None:
    # 0.35 / 0.55 m above the configured 0.45 m: no ground in the band round 0.45 m, found in
    # the band round 0.95 m (within max_height_error_m, 0.8 m). Less exact than near the
    # configured height: the level camera sees the ground only from h / tan(32 deg) = 1.3 /
    # 1.6 m to the 4 m range limit, beside far more canopy: within 8 cm and 2.5 deg, much
    # nearer than the configured 0.45 m.
    fit = fit_ground(
        frame(camera_height_m=height_m), INTR, CameraMount(), EST, np.random.default_rng(0)
    )
    assert not isinstance(fit, str), fit
    assert abs(fit.height_m - height_m) < 0.08 and abs(fit.pitch_deg) < 2.5


def test_fits_outside_the_plausible_range_are_refused() -> None:
    # The camera 1.40 m up is 0.95 m from the configured 0.45 m (more than 0.8 m); with a
    # 0.25 m gate, 0.80 m up (0.35 m off) is refused.
    fit = fit_ground(frame(camera_height_m=1.4), INTR, CameraMount(), EST, np.random.default_rng(0))
    assert isinstance(fit, str)
    tight = replace(EST, max_height_error_m=0.25)
    fit = fit_ground(
        frame(camera_height_m=0.8), INTR, CameraMount(), tight, np.random.default_rng(0)
    )
    # Planes within the limits only graze the ground's corner: few of the points lie on them.
    assert isinstance(fit, str) and fit.startswith("only ")
    assert fit.endswith("candidate points on the best plausible plane")
    # A wall 1.5 m ahead fills the frame: every plane through it is 90 deg from level.
    wall = np.full((480, 640), 1500, np.uint16)
    fit = fit_ground(wall, INTR, CameraMount(), EST, np.random.default_rng(0))
    assert fit == "no plausible ground plane"
    # Nothing valid in the lower image: no points at all.
    fit = fit_ground(
        np.zeros((480, 640), np.uint16), INTR, CameraMount(), EST, np.random.default_rng(0)
    )
    assert fit == f"0 ground points, fewer than {EST.min_points}"


def test_configured_mount_kept_while_the_ground_agrees() -> None:
    tracker = MountTracker(CameraMount(), EST)
    for _ in range(3 * EST.every_n_frames):
        assert tracker.update(frame(), INTR) == CameraMount()
    assert tracker.fits == 3 and tracker.rejected == 0
    assert not tracker.state.estimated and tracker.state.seen is not None


def test_tracker_fits_every_nth_frame_and_filters() -> None:
    tracker = MountTracker(CameraMount(), replace(EST, every_n_frames=2, alpha=0.5))
    low = frame(camera_height_m=0.35)
    tracker.update(low, INTR)  # the first fit is taken as it is
    assert tracker.fits == 1 and abs(tracker.mount.height_m - 0.35) < 0.015
    tracker.update(frame(), INTR)  # not a fitting frame
    assert tracker.fits == 1
    tracker.update(frame(), INTR)  # half way back to 0.45 m: 0.40 m
    assert tracker.fits == 2 and abs(tracker.mount.height_m - 0.40) < 0.015
    tracker.reset()
    assert tracker.mount == CameraMount() and tracker.fits == 0 and tracker.state.seen is None


# With the configured mount (0.45 m, level) a camera 0.35 m up and 5 deg down reads the ground
# z ahead at 0.45 - (0.35 - z sin 5) / cos 5 = 0.099 + 0.087 z above the ground: more than
# the 0.15 m clearance from z = 0.58 m to the 0.8 m near limit, over the whole corridor.
# A camera 0.55 m up (level) reads a 0.25 m box as 0.25 - 0.10 = 0.15 m high: not above
# the clearance, the box is hidden; 5 deg up hides it further (heights minus 0.087 z).
@pytest.mark.parametrize(
    ("scene", "stop_without", "stop_with"),
    [
        ({"camera_height_m": 0.35, "pitch_deg": 5.0}, True, False),  # open lane, false stop
        ({"camera_height_m": 0.40, "pitch_deg": 5.0, "roll_deg": 3.0}, False, False),
        ({"camera_height_m": 0.35}, False, False),
        ({"camera_height_m": 0.55, "obstacle_m": (0.0, 0.7, 0.4, 0.25)}, False, True),
        (
            {"pitch_deg": -5.0, "camera_height_m": 0.55, "obstacle_m": (0.0, 0.7, 0.4, 0.25)},
            False,
            True,
        ),
        ({"pitch_deg": 5.0, "obstacle_m": (0.0, 0.7, 0.4, 0.25)}, True, True),
        ({"camera_height_m": 0.35, "obstacle_m": (0.0, 0.7, 0.4, 0.4)}, True, True),
        # 0.9 m up, a 0.6 m box 0.7 m ahead: seen from its top (0.3 m under the camera) to the
        # frame's bottom row (0.7 x (479 - 236.8) / 387.3 = 0.44 m under it). The configured
        # 0.45 m puts those points 0.15 m to 0.01 m above the ground: hidden; the true 0.9 m,
        # 0.6-0.46 m above it: a stop.
        ({"camera_height_m": 0.9, "obstacle_m": (0.0, 0.7, 0.4, 0.6)}, False, True),
        ({"camera_height_m": 0.9}, False, False),
    ],
)
def test_a_mount_off_by_10_cm_or_5_deg_neither_stops_nor_hides(
    scene: dict[str, object], stop_without: bool, stop_with: bool
) -> None:
    depth = frame(**scene)
    without = Planner(NO_ESTIMATE).plan(depth, None, 0.0)
    with_ = Planner(CFG).plan(depth, None, 0.0)
    assert (without.source == Source.OBSTACLE) is stop_without
    assert (with_.source == Source.OBSTACLE) is stop_with
    assert with_.mount is not None and with_.mount.fits == 1
    assert without.mount is not None and not without.mount.estimated


def test_the_command_says_which_mount_it_used() -> None:
    cmd = Planner(CFG).plan(frame(camera_height_m=0.35, pitch_deg=5.0), None, 0.0)
    assert cmd.mount is not None and cmd.mount.estimated
    assert math.isclose(cmd.mount.height_m, 0.35, abs_tol=0.015)
    assert math.isclose(cmd.mount.pitch_deg, -5.0, abs_tol=0.3)
    record = cmd.mount.as_dict()
    assert set(record) == {
        "height_m",
        "pitch_deg",
        "roll_deg",
        "estimated",
        "fits",
        "rejected",
        "seen",
    }


def test_bad_range_is_named() -> None:
    with pytest.raises(ConfigError, match="min_range_m: 4.0 must be below max_range_m"):
        MountEstimateConfig(min_range_m=4.0, max_range_m=4.0)


def test_a_changed_mount_is_followed_within_a_second_at_10_hz() -> None:
    # The camera drops from 0.45 m to 0.35 m after the tracker has settled on 0.45 m. At
    # 10 Hz the default every_n_frames (5) fits twice within ten frames; each fit moves the
    # filtered height alpha = 0.3 of the way: 0.45 - 0.1 (1 - 0.7^2) = 0.399 m, and the
    # mount in use follows (each move beyond update_height_m, 2 cm).
    assert EST.every_n_frames * 2 <= 10
    tracker = MountTracker(CameraMount(), EST)
    for _ in range(3 * EST.every_n_frames):
        tracker.update(frame(), INTR)
    assert tracker.mount == CameraMount()
    low = frame(camera_height_m=0.35)
    heights = [tracker.update(low, INTR).height_m for _ in range(10)]
    assert heights[-1] == pytest.approx(0.399, abs=0.012)
    assert tracker.state.estimated
    # Within half a second (the first fit) it has moved 3 cm already.
    assert heights[4] == pytest.approx(0.42, abs=0.012)


def test_every_n_frames_is_bounded() -> None:
    from vinenav.config import parse

    for value, message in ((0, "is below the minimum 1"), (1001, "is above the maximum 1000")):
        tree = {"camera": {"mount_estimate": {"every_n_frames": value}}}
        with pytest.raises(
            ConfigError,
            match=rf"^camera\.mount_estimate\.every_n_frames: "
            rf"{value} {message}$",
        ):
            parse(tree, ["planner"])
