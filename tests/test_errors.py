"""One base class for every error vinenav raises on purpose; the config key convention."""

from __future__ import annotations

import pytest

from vinenav import errors
from vinenav.config import from_mapping
from vinenav.core.settings import LaneConfig, ObstacleConfig, VinenavConfig
from vinenav.errors import ConfigError, VinenavError


def test_every_error_is_a_vinenav_error_defined_once() -> None:
    classes = [getattr(errors, name) for name in errors.__all__]
    assert all(issubclass(c, VinenavError) for c in classes)
    assert all(c.__module__ == "vinenav.errors" for c in classes)


def test_old_names_are_the_same_classes() -> None:
    from vinenav.cnn.sidecar import ModelError
    from vinenav.config import ConfigError as LoaderConfigError
    from vinenav.core.planner import FrameError
    from vinenav.io.bags import BagError
    from vinenav.io.images import ImageError

    assert LoaderConfigError is errors.ConfigError
    assert (FrameError, ImageError) == (errors.FrameError, errors.ImageError)
    assert (ModelError, BagError) == (errors.ModelError, errors.BagError)


def test_replaced_builtin_bases_are_kept() -> None:
    # Callers that caught ValueError / RuntimeError before still catch the new classes.
    assert issubclass(errors.ConfigError, ValueError)
    assert issubclass(errors.BagError, ValueError)
    assert issubclass(errors.DeviceError, RuntimeError)
    assert issubclass(errors.ExportError, errors.TrainingError)
    assert not issubclass(errors.UsageError, ValueError)


def test_a_field_check_names_its_field_alone() -> None:
    with pytest.raises(
        ConfigError, match=r"^min_range_m: 5\.0 must be below max_range_m \(4\.0\)$"
    ):
        LaneConfig(min_range_m=5.0, max_range_m=4.0)


def test_the_loader_puts_the_path_in_front_wherever_the_dataclass_sits() -> None:
    bad = {"min_range_m": 5.0, "max_range_m": 4.0}
    with pytest.raises(ConfigError, match=r"^lane\.min_range_m: 5\.0 must be below max_range_m"):
        from_mapping(VinenavConfig, {"lane": bad})
    with pytest.raises(ConfigError, match=r"^sim\.lane\.min_range_m: 5\.0 must be below"):
        from_mapping(LaneConfig, bad, prefix="sim.lane")
    with pytest.raises(ConfigError, match=r"^ros\.planner\.obstacle\.roi_y: \[0\.5, 0\.5\] must"):
        from_mapping(ObstacleConfig, {"roi_y": [0.5, 0.5]}, prefix="ros.planner.obstacle")
    with pytest.raises(ConfigError, match=r"^min_range_m: 5\.0 must be below"):
        from_mapping(LaneConfig, bad)


def test_key_and_reason_are_kept_apart() -> None:
    exc = ConfigError("must be positive", key="lane.gain")
    assert (str(exc), exc.key, exc.reason) == (
        "lane.gain: must be positive",
        "lane.gain",
        "must be positive",
    )
    plain = ConfigError("x.yaml: configuration file not found")
    assert (str(plain), plain.key) == ("x.yaml: configuration file not found", None)
