"""What Python 3.11 added that the robot runtime uses, for Python 3.10 (ROS 2 Humble, Ubuntu
22.04, Jetson JetPack 6): :class:`StrEnum`. On 3.11+ it is the standard library's."""

from __future__ import annotations

import sys
from enum import Enum

if sys.version_info >= (3, 11):
    from enum import StrEnum
else:

    class StrEnum(str, Enum):
        """Members are their values as text: ``str(m)``, ``f"{m}"`` and ``m == "value"``."""

        def __str__(self) -> str:
            return str(self.value)

        def __format__(self, spec: str) -> str:
            return str(self.value).__format__(spec)


__all__ = ["StrEnum"]
