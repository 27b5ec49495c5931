"""LastSampling: the last call's tables found by identity, anything else made again."""

from __future__ import annotations

from vinenav.core.camera import CameraMount, Intrinsics
from vinenav.core.last_sampling import LastSampling
from vinenav.core.settings import LaneConfig


def _counting() -> tuple[LastSampling[LaneConfig, int], list[tuple[int, int]]]:
    calls: list[tuple[int, int]] = []

    def make(shape: tuple[int, int], intr: Intrinsics, cfg: LaneConfig, mount: CameraMount) -> int:
        calls.append(shape)
        return shape[0] * shape[1]

    return LastSampling(make), calls


def test_the_same_objects_are_made_once() -> None:
    last, calls = _counting()
    intr, cfg, mount = Intrinsics(), LaneConfig(), CameraMount()
    assert last.get((480, 640), intr, cfg, mount) == 307_200
    assert last.get((480, 640), intr, cfg, mount) == 307_200
    assert calls == [(480, 640)]


def test_an_equal_but_other_object_or_another_size_is_made_again() -> None:
    last, calls = _counting()
    intr, cfg, mount = Intrinsics(), LaneConfig(), CameraMount()
    last.get((480, 640), intr, cfg, mount)
    assert last.get((480, 640), intr, LaneConfig(), mount) == 307_200  # equal, not the same
    assert last.get((240, 320), intr, cfg, mount) == 76_800
    assert last.get((240, 320), intr, cfg, CameraMount(height_m=0.5)) == 76_800
    assert calls == [(480, 640), (480, 640), (240, 320), (240, 320)]
