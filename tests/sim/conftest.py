"""Shared helpers for the simulator tests: tiny hand-made MuJoCo scenes."""

from __future__ import annotations

from collections.abc import Callable

import pytest

from vinenav.sim import gl  # noqa: F401  (before mujoco: picks the GL backend)

pytest.importorskip("mujoco")

import mujoco  # noqa: E402  isort: skip


def scene(body: str, size: tuple[int, int] = (640, 480)) -> mujoco.MjModel:
    """A model with the two cameras the simulator expects and ``body`` in the world."""
    xml = f"""<mujoco>
      <statistic extent="1" center="0 0 0"/>
      <visual><global offwidth="{size[0]}" offheight="{size[1]}"/>
        <map znear="0.05" zfar="100"/><quality offsamples="0"/></visual>
      <asset><material name="red" rgba="1 0 0 1" emission="1"/></asset>
      <worldbody>
        <light directional="true" pos="0 0 5" dir="0 0 -1"/>
        <camera name="color" pos="0 0 0" xyaxes="0 -1 0 0 0 1"/>
        <camera name="depth" pos="0 0 0" xyaxes="0 -1 0 0 0 1"/>
        {body}
      </worldbody></mujoco>"""
    return mujoco.MjModel.from_xml_string(xml)


@pytest.fixture
def make_scene() -> Callable[..., mujoco.MjModel]:
    return scene
