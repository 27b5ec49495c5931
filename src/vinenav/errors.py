"""Every error vinenav raises on purpose, under one base class.

A :class:`VinenavError` is a *user* error: bad input, a bad setting, a missing file or
device. Its message says what is wrong and where, in one line, and the command line prints
just that line. Any other exception escaping vinenav is a bug.

Classes that replaced a ``ValueError`` (or ``RuntimeError``) keep it as a second base, so
code that caught the old type still catches the new one.
"""

from __future__ import annotations

__all__ = [
    "VinenavError",
    "BagError",
    "ConfigError",
    "DatasetError",
    "DeviceError",
    "ExportError",
    "FrameError",
    "ImageError",
    "ModelError",
    "OutputError",
    "PruneError",
    "QuantizeError",
    "SourceError",
    "TrainingError",
    "UsageError",
    "WeightsError",
]


class VinenavError(Exception):
    """Base of every error vinenav raises on purpose; the message is for the user."""


class UsageError(VinenavError):
    """The command line was used wrongly (a bad flag value or combination)."""


class ConfigError(VinenavError, ValueError):
    """A configuration value or file is wrong; the message names the dotted key.

    A dataclass's cross-field check does not know where the dataclass sits in a file, so it
    passes the field's own name as ``key``; :func:`vinenav.config.from_mapping` then puts the
    dotted path in front (``lane.min_range_m: ...``).
    """

    def __init__(self, message: str, *, key: str | None = None) -> None:
        self.key = key
        self.reason = message
        super().__init__(f"{key}: {message}" if key else message)


class FrameError(VinenavError, ValueError):
    """A depth or RGB frame the planner cannot use; the message says what is wrong."""


class ImageError(VinenavError, ValueError):
    """An image message or file cannot be turned into a frame; the message says why."""


class BagError(VinenavError, ValueError):
    """A bag cannot be read or written; the message names the file."""


class OutputError(VinenavError):
    """An output path may not be written: it exists (without ``--overwrite``) or it is, holds
    or lies inside an input of the same command; the message names the path."""


class DeviceError(VinenavError, RuntimeError):
    """No camera, a bad recording, or the device SDK refused; the message says which."""


class SourceError(VinenavError, ValueError):
    """A frame source cannot be opened as asked (unknown kind, missing file argument)."""


class ModelError(VinenavError, ValueError):
    """A model file or its sidecar is missing, corrupt or inconsistent; names the file."""


class DatasetError(VinenavError, ValueError):
    """A data set (manifest, images, splits) is missing or cannot serve the request."""


class TrainingError(VinenavError, ValueError):
    """The training workbench cannot make or convert a model with these inputs."""


class WeightsError(TrainingError):
    """Pretrained weights are missing or do not fit the network."""


class ExportError(TrainingError):
    """Export failed or the exported graph does not reproduce the torch model."""


class QuantizeError(TrainingError):
    """Quantisation could not run (no data, bad model)."""


class PruneError(TrainingError):
    """Pruning settings or the model do not allow pruning."""
