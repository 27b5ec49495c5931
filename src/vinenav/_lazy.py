"""Lazy public names for package ``__init__`` files (PEP 562 module ``__getattr__``).

A package lists ``name -> module`` and gets the module imported on first access of the
name, so ``import vinenav.sim`` does not load MuJoCo and ``import vinenav`` loads neither
torch nor ROS; ``from vinenav.core import Planner`` works as usual.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable, Mapping
from typing import Any


def attach(
    package: str, exports: Mapping[str, str]
) -> tuple[Callable[[str], Any], Callable[[], list[str]]]:
    """``__getattr__`` and ``__dir__`` for ``package`` exporting ``exports`` (name -> module)."""

    def __getattr__(name: str) -> Any:
        module = exports.get(name)
        if module is None:
            raise AttributeError(f"module {package!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(module), name)
        setattr(importlib.import_module(package), name, value)  # once: later lookups are plain
        return value

    def __dir__() -> list[str]:
        return sorted({*vars(importlib.import_module(package)), *exports})

    return __getattr__, __dir__
