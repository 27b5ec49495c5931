"""Opening a frame source by kind: a RealSense camera, a recording (RealSense or any bag), or
the simulator. Apart from :mod:`vinenav.io.sources` so the sources themselves, which yield its
``Frame``, never import back into the module that opens them."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from vinenav.errors import DeviceError, SourceError

if TYPE_CHECKING:
    from vinenav.sim.config import SimConfig

#: The kinds :func:`open_source` opens.
SOURCE_KINDS = ("realsense", "bag", "sim")


def open_source(
    spec: Sequence[str],
    *,
    width: int = 640,
    height: int = 480,
    fps: int = 30,
    sim: SimConfig | None = None,
    seed: int = 0,
) -> Any:
    """The frame source ``spec`` names: ``["realsense"]``, ``["bag", FILE]`` or ``["sim"]``.

    ``width``/``height``/``fps``: the RealSense streams; ``sim``: the simulator's settings
    (defaults if None), ``seed`` its episode seed.
    """
    if not spec:
        raise SourceError(f"no source given (one of {', '.join(SOURCE_KINDS)})")
    kind, rest = spec[0], list(spec[1:])
    if kind not in SOURCE_KINDS:
        raise SourceError(f"source {kind!r} is not one of {', '.join(SOURCE_KINDS)}")
    if kind == "bag":
        if len(rest) != 1:
            raise SourceError(
                "a bag source needs exactly one FILE (a RealSense recording or a bag)"
            )
        return open_recording(Path(rest[0]))
    if rest:
        raise SourceError(f"a {kind} source takes no file (got {' '.join(rest)})")
    if kind == "realsense":
        from vinenav.io.realsense import RealSenseLive

        try:
            return RealSenseLive(width, height, fps)
        except DeviceError as exc:
            raise SourceError(str(exc)) from exc
    from vinenav.sim.config import SimConfig
    from vinenav.sim.source import SimSource
    from vinenav.sim.wrappers import make_env

    return SimSource(make_env(sim if sim is not None else SimConfig()), seed=seed)


def open_recording(path: Path) -> Any:
    """A RealSense recording through the SDK when it is one, otherwise any bag via rosbags."""
    from vinenav.io.bags import BagFrames

    frames = BagFrames(path)  # a BagError names the file and the problem
    if frames.info.realsense and path.is_file() and path.suffix == ".db3":
        try:
            from vinenav.io.realsense import RealSensePlayback

            return RealSensePlayback(path)
        except (ImportError, DeviceError):
            pass  # no SDK, or one that cannot play it: rosbags reads it too
    return frames
