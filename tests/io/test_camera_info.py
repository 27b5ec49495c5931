"""Camera intrinsics from camera_info YAML / CameraInfo / RealSense JSON, and their errors."""

from __future__ import annotations

from pathlib import Path

import pytest

from vinenav.core.camera import Intrinsics
from vinenav.errors import ConfigError
from vinenav.io.bags import BagFamily, camera_info_message, typestore
from vinenav.io.camera_info import (
    as_record,
    intrinsics_from_mapping,
    intrinsics_from_message,
    read_camera_info,
)

K = [400.0, 0.0, 320.5, 0.0, 401.0, 240.5, 0.0, 0.0, 1.0]
EXPECTED = Intrinsics(width=640, height=480, fx=400.0, fy=401.0, cx=320.5, cy=240.5)


@pytest.mark.parametrize(
    "data",
    [
        {"image_width": 640, "image_height": 480, "camera_matrix": {"rows": 3, "data": K}},
        {"width": 640, "height": 480, "k": K},
        {"width": 640, "height": 480, "K": K, "D": [0.0] * 5},  # ROS 1 capitals
        {"width": 640, "height": 480, "fx": 400, "fy": 401, "ppx": 320.5, "ppy": 240.5},
        {"width": 640, "height": 480, "fx": 400, "fy": 401, "cx": 320.5, "cy": 240.5},
    ],
)
def test_every_layout_gives_the_same_intrinsics(data: dict[str, object]) -> None:
    assert intrinsics_from_mapping(data) == EXPECTED


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ([1, 2], "camera info: expected a mapping of camera parameters, got [1, 2]"),
        ({"k": K}, "camera info: no image size (image_width/image_height or width/height)"),
        (
            {"width": 640, "height": 480},
            "camera info: no camera matrix (camera_matrix.data, k/K, or fx, fy, ppx/cx, ppy/cy)",
        ),
        (
            {"width": 640, "height": 480, "k": [1, 2, 3]},
            "camera info: k must hold 9 numbers (row-major 3x3), got [1, 2, 3]",
        ),
        ({"width": "640", "height": 480, "k": K}, "camera info: width is '640', not a number"),
        (
            {"width": 640.5, "height": 480, "k": K},
            "camera info: image size 640.5 x 480 is not positive whole pixels",
        ),
        (
            {"width": 640, "height": 480, "k": [0.0, 0, 1, 0, 1, 1, 0, 0, 1]},
            "camera info: focal lengths fx 0, fy 1 must be positive",
        ),
    ],
)
def test_errors_say_what_is_wrong(data: object, message: str) -> None:
    with pytest.raises(ConfigError) as exc:
        intrinsics_from_mapping(data)
    assert str(exc.value) == message


def test_files_yaml_and_json(tmp_path: Path) -> None:
    yaml_file = tmp_path / "ost.yaml"
    yaml_file.write_text(
        f"image_width: 640\nimage_height: 480\ncamera_matrix:\n  rows: 3\n  cols: 3\n  data: {K}\n"
    )
    assert read_camera_info(yaml_file) == EXPECTED
    json_file = tmp_path / "rs.json"
    json_file.write_text(
        '{"width": 640, "height": 480, "fx": 400, "fy": 401, "ppx": 320.5, "ppy": 240.5}'
    )
    assert read_camera_info(json_file) == EXPECTED
    broken = tmp_path / "broken.json"
    broken.write_text("{")
    with pytest.raises(ConfigError, match=rf"^{broken}: not a camera info file \("):
        read_camera_info(broken)
    with pytest.raises(ConfigError, match=rf"^{tmp_path / 'gone.yaml'}: cannot read camera info"):
        read_camera_info(tmp_path / "gone.yaml")


@pytest.mark.parametrize("family", [BagFamily.ROS1, BagFamily.MCAP])
def test_camera_info_messages_round_trip(family: BagFamily) -> None:
    msg = camera_info_message(typestore(family), family, EXPECTED, 1.5, "camera_depth")
    assert intrinsics_from_message(msg) == EXPECTED
    assert as_record(EXPECTED, "depth") == {
        "source": "depth",
        "fx": 400.0,
        "fy": 401.0,
        "cx": 320.5,
        "cy": 240.5,
        "width": 640,
        "height": 480,
    }
