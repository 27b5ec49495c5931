"""A block driven through a real ROS 2 node process (vinenav.sim.ros_bridge): the MuJoCo
block simulator publishes frames, camera_info and odometry, the node answers on cmd_vel,
in lockstep under Fast DDS (loopback only, as scripts/test.sh runs it).

A small block (2 rows of 8 m, headland 5 m, 160 x 120 frames, no CNN) goes from ~/enable
true to the node's done; the same episode in-process (vinenav.sim.block) must give the
same rows, turns, phases and commands: the node only converts messages.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from dataclasses import dataclass, replace

import numpy as np
import pytest

pytest.importorskip("rclpy")

from vinenav.config import replace_paths  # noqa: E402
from vinenav.core.block import BlockFollower  # noqa: E402
from vinenav.core.settings import VinenavConfig  # noqa: E402
from vinenav.factory import create_planner  # noqa: E402
from vinenav.ros.session import DISABLED  # noqa: E402
from vinenav.sim.block import block_metrics, expected_rows, simulate_block  # noqa: E402
from vinenav.sim.config import SimConfig  # noqa: E402
from vinenav.sim.env import BLOCK_DONE  # noqa: E402
from vinenav.sim.ros_bridge import (  # noqa: E402
    BlockEpisode,
    NodeProcess,
    Ros2Bridge,
    bridge_node_config,
    check_limits,
    phase_runs,
)
from vinenav.sim.wrappers import EpisodeRecorder, make_env  # noqa: E402

pytestmark = [pytest.mark.ros2, pytest.mark.sim]

SEED = 3
VIN = replace_paths(
    VinenavConfig(), {"planner.model": "none", "block.rows": 2, "block.headland_m": 5.0}
)
SIM = replace(
    replace_paths(
        SimConfig(),
        {
            "row_length_m": 8.0,
            "image_scale": 0.25,
            "rows_per_side": 1,
            "block.rows": 2,
            "block.headland_m": 5.0,
            "block.end": "stop",  # the episode runs on to the follower's done
        },
    ),
    camera=VIN.camera,
)
WHOLE_BLOCK = [
    "follow_row",
    "row_end",
    "exit",
    "turn",
    "enter",
    "follow_row",
    "row_end",
    "exit",
    "done",
]


@dataclass
class Loop:
    bridge: Ros2Bridge
    proc: NodeProcess
    env: EpisodeRecorder
    #: the next episode's stamp base (the node refuses frames older than its last)
    base_s: float = 0.0

    def episode(self, seed: int) -> BlockEpisode:
        return BlockEpisode(self.bridge, self.env, SIM, seed, self.base_s)

    def finish(self, episode: BlockEpisode) -> str:
        self.base_s = episode.stamp_s + 1.0
        return episode.finish()


@pytest.fixture(scope="module")
def loop(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Loop]:
    assert os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE") == "LOCALHOST", (
        "run the ROS 2 tests inside `unshare -n` with ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST "
        "(scripts/test.sh does)"
    )
    work = tmp_path_factory.mktemp("bridge")
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("ROS_HOME", str(work / "ros_home"))
        mp.setenv("ROS_LOG_DIR", str(work / "ros_home" / "log"))
        config = bridge_node_config(VIN)
        proc = NodeProcess(config, work)
        bridge = None
        try:
            bridge = Ros2Bridge(config.ros, proc.fqn, timeout_s=10.0)
            bridge.wait_ready(proc)
            with make_env(SIM) as env:
                yield Loop(bridge, proc, EpisodeRecorder(env))
        finally:
            if bridge is not None:
                bridge.close()
            proc.stop()


def _run(episode: BlockEpisode) -> None:
    while not episode.done:
        episode.step()


def test_a_block_driven_through_the_node_is_the_block_driven_in_process(loop: Loop) -> None:
    """~/enable true to done: the phases in order on ~/block_state, both rows in order, no
    collision, a command for every frame, every command within the limits; the same episode
    in-process: the same rows, turns and phases, and the same commands over the first row."""
    seen, sent = len(loop.bridge.block_states), len(loop.bridge.commands)
    episode = loop.episode(SEED)
    _run(episode)
    assert loop.finish(episode) == "disabled"
    log = episode.log
    assert loop.bridge.spin_until(lambda: loop.bridge.phases[-1:] == ["done"], 5.0)
    assert phase_runs(loop.bridge.block_states[seen:]) == WHOLE_BLOCK
    assert (log.outcome, log.collision) == (BLOCK_DONE, None)
    assert log.rows_done == expected_rows(2, 1) == [0, 1]
    assert all(r.missing == "" for r in episode.replies), "a frame without its command"
    commands = loop.bridge.commands[sent:]
    assert len(commands) == len(episode.replies) + 1  # and the switch's zero
    assert commands[-1][1:] == (0.0, 0.0)
    assert check_limits(commands, VIN) == []
    assert any(lin > 0.3 for _, lin, _ in commands) and any(ang > 0.3 for *_, ang in commands)
    # The last frame's state: done, with the follower's reason.
    last = episode.replies[-1].state
    assert last is not None and last["block"] == {
        "phase": "done",
        "row": 2,
        "rows": 2,
        "turns": 1,
        "why": "block done: 2 rows",
    }

    planner = create_planner(VIN, on_missing_model="depth")
    inproc = simulate_block(BlockFollower(planner), SIM, 1, SEED, progress=False)
    ref = inproc.logs[0]
    ours, theirs = block_metrics(log, 2, 1), inproc.figures["per_episode"][0]
    for key in ("outcome", "rows_done", "turns_succeeded", "collisions"):
        assert ours[key] == theirs[key], key
    assert ours["turn_time_s"] == pytest.approx(theirs["turn_time_s"], abs=0.3)
    assert phase_runs([{"phase": p} for p in ref.phases]) == WHOLE_BLOCK
    # Step by step over the first row (up to its row end): the same command and pose to
    # 1e-9 (stamps pass through integer nanoseconds, the rest of the conversion is exact).
    # Not over the whole block: the in-process run has the unrounded stamps, and a 1e-10 s
    # difference may tip a threshold on a later frame.
    first = ref.phases.index("row_end") + 1
    assert log.phases[:first] == ref.phases[:first]
    got, want = np.array(log.rows[:first]), np.array(ref.rows[:first])
    cols = [log.COLUMNS.index(c) for c in ("x", "y", "yaw", "linear", "angular")]
    np.testing.assert_allclose(got[:, cols], want[:, cols], rtol=0, atol=1e-9)


def test_switching_the_node_off_mid_turn_stops_the_robot_at_once_with_the_reason(
    loop: Loop,
) -> None:
    """~/enable false in the headland turn: one zero command at once, the state says why;
    the frames after it get a state (disabled) and no command, so the bridge drives zero."""
    episode = loop.episode(SEED + 1)
    turning = 0
    while turning < 5:
        reply = episode.step()
        assert not episode.done, episode.log.outcome
        phase = reply.state["block"]["phase"] if reply.state else ""
        turning += phase == "turn"
        if turning:
            assert phase == "turn"
            assert reply.command.linear_m_s > 0.0
    sent, states = len(loop.bridge.commands), len(loop.bridge.states)
    assert loop.bridge.set_enabled(False) == "disabled"
    assert loop.bridge.spin_until(lambda: len(loop.bridge.commands) > sent, 5.0)
    assert loop.bridge.commands[sent][1:] == (0.0, 0.0)
    assert loop.bridge.spin_until(lambda: len(loop.bridge.states) > states, 5.0)
    state = loop.bridge.states[states]
    assert (state["source"], state["reason"], state["linear"], state["angular"]) == (
        "stop",
        "disabled by ~/enable",
        0.0,
        0.0,
    )
    reply = episode.step()
    assert reply.missing.startswith("the node is switched off (~/enable): ")
    assert reply.state is not None and reply.state["enabled"] is False
    assert reply.state["reason"] == DISABLED
    assert (reply.command.linear_m_s, reply.command.angular_rad_s) == (0.0, 0.0)
    assert len(loop.bridge.commands) == sent + 1  # nothing more on cmd_vel
    assert loop.bridge.stats.disabled >= 1
    loop.base_s = episode.stamp_s + 1.0


def test_a_node_that_is_not_there_is_named(loop: Loop) -> None:
    """A bridge for a node nobody runs: the wait for it fails with what is missing."""
    other = Ros2Bridge(bridge_node_config(VIN).ros, "/nobody", timeout_s=1.0)
    try:
        with pytest.raises(RuntimeError, match=r"^the node /nobody did not come up within 1 s"):
            other.wait_ready(timeout_s=1.0)
    finally:
        other.close()


def test_commands_outside_the_limits_are_named() -> None:
    """check_limits: 0 <= linear <= control.max_linear_m_s (1.0), |angular| <= 1.0, finite."""
    commands = [
        ((1, 0), 1.0, -1.0),  # at the limits: within
        ((2, 0), 1.01, 0.0),
        ((3, 5), -0.1, 0.0),  # no reversing
        ((4, 0), 0.5, 1.5),
        ((5, 0), float("nan"), 0.0),
    ]
    assert check_limits(commands, VIN) == [
        "(2, 0): linear 1.01, angular 0.0",
        "(3, 5): linear -0.1, angular 0.0",
        "(4, 0): linear 0.5, angular 1.5",
        "(5, 0): linear nan, angular 0.0",
    ]
