"""The game core: SpanTask.step decides how every step ends, for both turn structures."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.error import ResetNeeded

import sb3_span  # noqa: F401
from sb3_span.envs import span_parallel_v0
from sb3_span.envs.span_env import SpanningEnv
from sb3_span.envs.task import SpanTask


def hexagon(task: SpanTask, cx: float, row: int, arm: int = 0) -> int:
    """The sub-action of ``arm`` that places a hexagon centred at real x = ``cx`` on ``row`` (must be legal)."""
    offset = (int(round(cx - row / 2)), row)  # noqa: RUF046
    for sub in np.flatnonzero(task.masks[arm]):
        if task.placement(int(sub)) == (0, offset):
            return int(sub)
    raise AssertionError(f"arm {arm} cannot place a hexagon at {offset}")


def fresh(gap: int = 3, **kwargs) -> SpanTask:
    task = SpanTask(**kwargs)
    task.reset(gap)
    return task


def test_step_before_reset_and_after_the_end_needs_a_reset():
    task = SpanTask()
    with pytest.raises(ResetNeeded):
        task.step({0: 0})
    task.reset(3)
    out = task.step({1: hexagon(task, 4.5, 1, arm=0)})  # arm 1 is not on turn
    assert out.terminated and out.termination == "invalid"
    with pytest.raises(ResetNeeded):
        task.step({0: 0})


@pytest.mark.parametrize("actions", [{1: "legal"}, {}, {0: None}, {0: "legal", 1: "legal"}, {0: "masked"}])
def test_alternating_steps_that_are_not_one_legal_placement_of_the_acting_arm_are_invalid(actions):
    task = fresh()
    legal, masked = hexagon(task, 4.5, 1), int(np.flatnonzero(~task.masks[0])[0])
    out = task.step({arm: {"legal": legal, "masked": masked}.get(a) for arm, a in actions.items()})
    assert (out.reward, out.terminated, out.truncated, out.termination) == (-2.0, True, False, "invalid")
    assert task.n_steps == 1 and not task.masks.any() and task.assembly.structure.n_blocks == 0


def test_simultaneous_arms_collide_when_they_place_in_the_same_place():
    task = fresh(arms="simultaneous")
    sub = hexagon(task, 4.5, 1)
    out = task.step({0: sub, 1: sub})
    assert (out.reward, out.terminated, out.termination) == (-2.0, True, "collision")
    assert task.assembly.structure.n_blocks == 0


def test_keeping_hold_costs_per_holding_arm_with_simultaneous_arms_only():
    def second_step(arms: str, keep_holding: float) -> float:
        task = fresh(arms=arms, rewards={"keep_holding": keep_holding})
        task.step({0: hexagon(task, 4.5, 1, arm=0)})
        return task.step({1: hexagon(task, 6, 2, arm=1)}).reward  # arm 0 holds its block meanwhile

    assert second_step("simultaneous", -0.1) - second_step("simultaneous", 0.0) == pytest.approx(-0.1)
    assert second_step("alternate", -0.1) == second_step("alternate", 0.0)  # waiting for its turn is free
    # and an arm that holds nothing waits for free
    task = fresh(arms="simultaneous")
    assert task.step({0: None, 1: hexagon(task, 4.5, 1, arm=1)}).reward == pytest.approx(-0.2 + 0.05)


def test_dead_end_is_decided_after_the_placement_with_its_cost():
    """7 x 3 grid, gap 3: the second hexagon closes the gap (-0.2 + 0.05 + 0.4) and leaves no room: -2 more."""
    task = fresh(n_cols=7, n_rows=3, gap_range=(3, 3), max_steps=10)
    first = task.step({0: 13})
    assert not first.terminated and task.masks[1].any()
    out = task.step({1: 0})
    assert (out.terminated, out.termination) == (True, "dead_end")
    assert out.reward == pytest.approx(-0.2 + 0.05 + 0.4 - 2.0)
    assert not task.placement_mask(0).any() and not task.placement_mask(1).any()


def test_truncation_keeps_the_masks_and_is_not_termination():
    task = fresh(gap=7, max_steps=1, arms="simultaneous")
    out = task.step({0: hexagon(task, 1.5, 1)})
    assert (out.terminated, out.truncated, out.termination) == (False, True, "truncated")
    np.testing.assert_array_equal(task.masks[0], task.placement_mask(0))
    assert task.masks.any() and task.over


def test_simultaneous_masks_with_the_lookahead_are_per_arm():
    """Figure 3: arm 1 holds a hexagon on a slanted face; letting go of it tips it, so arm 1 may only keep
    holding, while arm 0 may place only where the block then stands when arm 1 lets go later."""
    task = fresh(arms="simultaneous", mask_unstable=True)
    task.step({0: hexagon(task, 4.5, 1, arm=0)})
    task.step({1: hexagon(task, 6, 2, arm=1)})
    assert dict(task.assembly.held) == {0: 2, 1: 3}
    assert not task.masks[1].any()
    kept = {task.placement(int(s)) for s in np.flatnonzero(task.masks[0])}
    assert (0, (6, 3)) in kept  # hexagon centre (7.5, 3): continues the arch over block 3
    geometric = SpanTask(arms="simultaneous")  # the same state without the lookahead
    geometric.reset(3)
    geometric.step({0: hexagon(geometric, 4.5, 1, arm=0)})
    geometric.step({1: hexagon(geometric, 6, 2, arm=1)})
    assert geometric.masks[1].any() and geometric.masks[0].sum() > task.masks[0].sum()
    out = geometric.step({0: None, 1: hexagon(geometric, 1.5, 1, arm=1)})  # what the lookahead kept arm 1 from
    assert out.termination == "collapse"


def test_the_turn_structure_is_the_faces_choice_not_a_user_keyword():
    assert gym.make("Span-v0").unwrapped.task.arms == "alternate"
    assert span_parallel_v0.parallel_env().task.arms == "simultaneous"
    with pytest.raises(ValueError, match=r"unknown keyword arguments \['arms'\]"):
        gym.make("Span-v0", arms="simultaneous")
    with pytest.raises(ValueError, match=r"unknown keyword arguments \['arms'\]"):
        span_parallel_v0.parallel_env(arms="alternate")
    with pytest.raises(ValueError, match="arms='both' is not allowed"):
        SpanTask(arms="both")


def test_one_source_of_defaults_for_the_task_and_both_faces():
    """SpanTask's defaults are experiment 1's task: the bare env, Span-v0 and the PettingZoo env agree."""
    from sb3_span.envs.planner import make_task

    shapes = {
        SpanningEnv().observation_space["observation"].shape,
        gym.make("Span-v0").observation_space["observation"].shape,
        span_parallel_v0.parallel_env().observation_space("arm_0")["observation"].shape,
    }
    assert shapes == {(22, 10, 15)}
    with pytest.raises(ValueError, match=r"unknown keyword arguments \['colour'\]"):
        make_task("Span-v0", colour="red")  # the planner's kwargs go through the envs' one check


@pytest.mark.parametrize("actions", [{2: 0}, {0: -1}, {0: 10**6}, {0: 1.5}, {0: True}])
def test_step_names_a_bad_arm_or_sub_action(actions):
    task = fresh()
    with pytest.raises(ValueError, match=r"is not allowed; allowed: arms 0\.\.1, each a sub-action 0\.\."):
        task.step(actions)
    assert task.n_steps == 0 and not task.over  # nothing happened


@pytest.mark.parametrize("kwargs", [dict(), dict(mask_unstable=True), dict(arms="simultaneous")])
def test_a_reset_after_an_episode_starts_from_the_bare_grounds_state(kwargs):
    """Resets reuse the gap's masks and free distance (they are the same every time): equal to a fresh task's."""
    task, fresh_task = fresh(**kwargs), fresh(**kwargs)
    task.step({0: hexagon(task, 4.5, 1, arm=0)})
    task.step({1: hexagon(task, 6, 2, arm=1)})
    task.reset(3)
    np.testing.assert_array_equal(task.masks, fresh_task.masks)
    np.testing.assert_array_equal(task.masks[0], task.placement_mask(0))
    assert task.assembly.free_distance() == fresh_task.assembly.free_distance() == task._distance
    assert task.step({0: hexagon(task, 4.5, 1, arm=0)}).reward == fresh_task.step({0: hexagon(fresh_task, 4.5, 1)}).reward
