"""Training augmentation: the paper's zoom and brightness, mirroring, and colour shifts."""

from __future__ import annotations

import numpy as np
import pytest

from vinenav.errors import ConfigError
from vinenav.training.data import Augment, shift_colour

pytestmark = pytest.mark.train


def pixel(r: int, g: int, b: int) -> np.ndarray:
    return np.array([[[r, g, b]]], np.uint8)


@pytest.mark.parametrize(
    ("hue_deg", "expected"),
    [(120.0, (0, 255, 0)), (-120.0, (0, 0, 255)), (240.0, (0, 0, 255)), (60.0, (255, 255, 0))],
)
def test_hue_turns_pure_red_round_the_colour_wheel(
    hue_deg: float, expected: tuple[int, int, int]
) -> None:
    assert tuple(shift_colour(pixel(255, 0, 0), hue_deg, 1.0)[0, 0]) == expected


def test_saturation_gain_zero_gives_grey_and_greys_stay_grey() -> None:
    # HSV value of (200, 100, 50) is 200: no saturation leaves (200, 200, 200).
    assert tuple(shift_colour(pixel(200, 100, 50), 0.0, 0.0)[0, 0]) == (200, 200, 200)
    grey = np.full((4, 5, 3), 90, np.uint8)
    np.testing.assert_array_equal(shift_colour(grey, 75.0, 1.8), grey)


def test_colour_augmentation_is_off_by_default_and_seeded() -> None:
    rng = np.random.default_rng(0)
    img = rng.integers(0, 256, (24, 32, 3), dtype=np.uint8)
    plain, _ = Augment(zoom=0.0, brightness=0.0)(img, np.random.default_rng(1))
    np.testing.assert_array_equal(plain, img)
    a, _ = Augment(zoom=0.0, brightness=0.0, colour=0.5)(img, np.random.default_rng(1))
    b, _ = Augment(zoom=0.0, brightness=0.0, colour=0.5)(img, np.random.default_rng(1))
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, img)


def test_mirror_flips_columns_and_says_so() -> None:
    img = np.zeros((2, 3, 3), np.uint8)
    img[:, 0] = 255  # left column white
    for seed in range(20):
        out, mirrored = Augment(zoom=0.0, brightness=0.0, mirror=True)(
            img, np.random.default_rng(seed)
        )
        assert (out[0, 2, 0] == 255) == mirrored
        assert (out[0, 0, 0] == 255) == (not mirrored)


def test_pruning_fine_tune_reuses_the_checkpoints_augmentation() -> None:
    aug = Augment.from_training({"zoom": 0.1, "mirror": True, "colour": 0.5, "epochs": 3})
    assert aug == Augment(zoom=0.1, brightness=0.2, mirror=True, colour=0.5)
    assert Augment.from_training({}) == Augment()


def halves(left: int, right: int) -> np.ndarray:
    img = np.zeros((12, 16, 3), np.uint8)
    img[:, :8] = left
    img[:, 8:] = right
    return img


def test_trivial_augment_leaves_out_the_geometric_operations() -> None:
    from vinenav.training.data import GEOMETRIC_OPS, _photometric_trivial

    space = _photometric_trivial()._augmentation_space(31)
    assert not set(space) & set(GEOMETRIC_OPS)
    assert {"Brightness", "Color", "Contrast", "Solarize", "Equalize"} <= set(space)


def test_trivial_augment_moves_no_pixel_and_is_seeded() -> None:
    from vinenav.training.data import trivial_augment

    img = halves(60, 200)
    changed = 0
    for seed in range(40):
        out = trivial_augment(img, seed)
        assert out.shape == img.shape and out.dtype == np.uint8
        # Each half stays uniform away from the edge (sharpness filters the two columns
        # beside it): no shift, shear or rotation moved the edge.
        assert (out[:, :7] == out[0, 0]).all() and (out[:, 9:] == out[0, 15]).all()
        changed += int(not np.array_equal(out, img))
        assert np.array_equal(out, trivial_augment(img, seed))
    assert changed > 10


def test_random_erasing_replaces_one_rectangle() -> None:
    from vinenav.training.data import random_erase

    img = np.full((40, 50, 3), 128, np.uint8)
    for seed in range(20):
        out = random_erase(img, np.random.default_rng(seed))
        ys, xs = np.nonzero((out != 128).any(axis=2))
        box = (ys.max() - ys.min() + 1) * (xs.max() - xs.min() + 1)
        # 2-20 % of the 2000 pixels (rounding of the sides), nearly all of it noise.
        assert 30 <= box <= 440 and ys.size >= 0.95 * box


def test_augment_options_read_from_training_and_checked() -> None:
    aug = Augment.from_training({"trivial_augment": True, "erase": 0.25})
    assert aug.trivial and aug.erase == 0.25
    assert not Augment.from_training({}).trivial
    with pytest.raises(ConfigError, match=r"erase probability must be in \[0, 1\], got 1.5"):
        Augment(erase=1.5)
    img = halves(30, 220)
    plain = Augment(zoom=0.0, brightness=0.0, erase=1.0)
    out, mirrored = plain(img, np.random.default_rng(0))
    assert not mirrored and out.shape == img.shape and not np.array_equal(out, img)
