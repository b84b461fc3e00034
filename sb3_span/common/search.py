"""Policy-guided search at decision time (issue #27): a beam search over placements that takes a trained
policy's action probabilities as its prior and the env's task as an exact model.

Greedy play commits to the policy's first choice at every step; one collapse, or a design that wanders, ends
the episode. The search instead keeps the ``beam_width`` most probable partial designs (by the policy's summed
log-probabilities) and, at every placement, plays at most ``budget`` candidate placements on the task: each one
is a real transition (the release is checked by the stability LP, as in the env) that is then taken back. It
returns the first design that succeeds, so the shallowest one found: the fewest blocks among those it tried.

The budget counts *candidate placements per placement*; every candidate costs one LP solve for its release, and
expanding a partial design costs the solves of its action mask (the lookahead of ``mask_unstable``) and of
replaying it. :class:`SearchResult` reports the LP solves it really made (``lp_calls``), counted by the
stability models.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import torch as th

from sb3_span.envs.constants import MASK_KEY, OBS_KEY, SUCCESS


@dataclass
class SearchResult:
    """What :func:`policy_search` found for one gap."""

    gap: int
    actions: list[int]  #: the design's actions (the env's action numbers), in order
    success: bool
    blocks: int  #: blocks of the design (of the deepest partial design tried when it failed)
    lp_calls: int  #: LP solves made by the search
    candidates: int  #: candidate placements played
    seconds: float
    termination: str | None  #: "success", or why the search stopped ("no_candidates", "max_steps", "time_limit")
    placements: list[dict[str, Any]] = field(default_factory=list)  #: per depth: beams, candidates, LP calls

    def as_dict(self) -> dict[str, Any]:
        """The result as plain JSON types."""
        return {
            "gap": self.gap,
            "actions": [int(a) for a in self.actions],
            "success": self.success,
            "blocks": self.blocks,
            "lp_calls": self.lp_calls,
            "candidates": self.candidates,
            "seconds": round(self.seconds, 3),
            "termination": self.termination,
        }


@dataclass
class _Node:
    actions: list[int]
    log_prob: float
    blocks: int


def policy_log_probs(model, observation: dict[str, np.ndarray]) -> np.ndarray:
    """The masked log-probabilities ``log pi(a | s)`` of every action (``-inf`` where masked) of an SB3 model
    with a discrete policy: SACD's actor, or a policy with ``get_distribution(obs, action_masks=...)``
    (MaskablePPO, MaskableA2C).

    :param observation: one Dict observation with the ``"action_mask"`` key
    """
    policy = model.policy
    mask = np.asarray(observation[MASK_KEY], dtype=bool)
    with th.no_grad():
        obs_tensor, _ = policy.obs_to_tensor(observation)
        valid = th.as_tensor(mask[None], device=policy.device)
        actor = getattr(policy, "actor", None)
        if actor is not None and hasattr(actor, "action_log_probs"):
            log_probs = actor.action_log_probs(obs_tensor, valid)[0]
        elif hasattr(policy, "get_distribution"):
            dist = policy.get_distribution(obs_tensor, action_masks=mask[None])
            log_probs = th.log_softmax(dist.distribution.logits, dim=-1)[0]
        else:
            raise ValueError(
                f"{type(model).__name__} has no discrete action distribution to search with; allowed: SACD, "
                "MaskablePPO, MaskableA2C"
            )
    out = log_probs.cpu().numpy().astype(np.float64)
    out[~mask] = -np.inf
    return out


def _check(budget: Any, width: Any, time_limit: Any, second: str = "beam_width") -> None:
    for name, value in (("budget", budget), (second, width)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
            raise ValueError(f"{name}={value!r} is not allowed; allowed: an integer >= 1")
    if width > budget:
        raise ValueError(f"{second}={width} exceeds budget={budget}; allowed: 1 <= {second} <= budget")
    if time_limit is not None and not (
        isinstance(time_limit, (int, float)) and not isinstance(time_limit, bool) and 0 < time_limit < float("inf")
    ):
        raise ValueError(f"time_limit={time_limit!r} is not allowed; allowed: a finite number of seconds > 0, or None")


def policy_search(
    model, env, gap: int, budget: int = 32, beam_width: int = 4, time_limit: float | None = None
) -> SearchResult:
    """Search a design of ``gap`` with ``model``'s policy as the prior and ``env``'s task as the model.

    :param model: a trained SB3 model with a discrete masked policy (see :func:`policy_log_probs`)
    :param env: the centralised env (``SpanningEnv``, wrappers allowed) whose rules the design must obey; its
        episode state is replaced (reset it before playing it again)
    :param gap: the gap to bridge (any gap the env's grid holds)
    :param budget: candidate placements played per placement, shared by the beams
    :param beam_width: partial designs kept after each placement
    :param time_limit: stop after this many seconds (None: no limit)
    """
    _check(budget, beam_width, time_limit)
    task, gap = _start(env, gap)
    t0 = time.perf_counter()
    solves0 = _lp_solves(task)  # the gap's stability model, kept across resets of the same gap
    beams = [_Node([], 0.0, 0)]
    candidates = 0
    placements: list[dict[str, Any]] = []
    termination = "max_steps"
    deepest = beams[0]
    for depth in range(task.max_steps):
        seen: dict[tuple, _Node] = {}
        successes: list[_Node] = []
        per_beam = max(1, budget // len(beams))
        played = 0
        for node in beams:
            _replay(task, gap, node.actions)
            arm = task.acting_arm
            mask = _legal(task, arm)
            if not mask.any():
                continue  # a dead end: nothing may be placed here
            observation = {OBS_KEY: task.observation(arm), MASK_KEY: mask.reshape(-1).astype(np.int8)}
            log_probs = policy_log_probs(model, observation)
            legal = np.flatnonzero(mask.reshape(-1))
            for action in legal[np.argsort(-log_probs[legal], kind="stable")][:per_beam]:
                out = task.apply({arm: task.encoding.split(int(action))[1]})
                child = _Node([*node.actions, int(action)], node.log_prob + float(log_probs[action]), node.blocks + 1)
                if out.termination == SUCCESS:
                    successes.append(child)
                elif not out.terminated:
                    # Two orders of the same placements can reach one state: keep it once (the likelier), so
                    # the beam holds different designs
                    key = _state_key(task)
                    if key not in seen or seen[key].log_prob < child.log_prob:
                        seen[key] = child
                task.undo(out)
                played += 1
        candidates += played
        placements.append({"depth": depth, "beams": len(beams), "candidates": played, "lp_calls": _lp_solves(task) - solves0})
        if successes:
            best = max(successes, key=lambda n: n.log_prob)
            return _result(task, gap, best, True, SUCCESS, solves0, candidates, t0, placements)
        if not seen:
            termination = "no_candidates"
            break
        beams = sorted(seen.values(), key=lambda n: -n.log_prob)[:beam_width]
        deepest = beams[0]
        if time_limit is not None and time.perf_counter() - t0 > time_limit:
            termination = "time_limit"
            break
    return _result(task, gap, deepest, False, termination, solves0, candidates, t0, placements)


class _OutOfBudget(Exception):
    pass


def depth_first_search(
    model,
    env,
    gap: int,
    budget: int = 32,
    branching: int = 4,
    time_limit: float | None = None,
    fewest: bool = False,
) -> SearchResult:
    """Search a design of ``gap`` depth first: the policy's likeliest placement first, the next likeliest
    (at most ``branching`` per state) when everything below a placement fails; states reached twice (two orders
    of the same placements) are searched once. At most ``budget * max_steps`` candidate placements in all, so
    ``budget`` per placement of the longest episode the env allows; each is played on the task (its release
    checked by the LP) and taken back, as the exact planner does.

    :param model: a trained SB3 model with a discrete masked policy (see :func:`policy_log_probs`)
    :param env: the centralised env (its episode state is replaced: reset it before playing it again)
    :param gap: the gap to bridge (any gap the env's grid holds)
    :param budget: candidate placements per placement (see above)
    :param branching: placements tried per state, likeliest first
    :param time_limit: stop after this many seconds (None: no limit)
    :param fewest: after the first design, go on with what is left of the budget and time for designs with
        fewer blocks (branch and bound on the block count) and return the fewest found; False: the first one
    """
    _check(budget, branching, time_limit, second="branching")
    if not isinstance(fewest, bool):
        raise ValueError(f"fewest={fewest!r} is not allowed; allowed: True or False")
    task, gap = _start(env, gap)
    t0, solves0 = time.perf_counter(), _lp_solves(task)
    limit = budget * task.max_steps
    visited: set[tuple] = set()
    path: list[int] = []
    best: list[int] | None = None
    state = {"candidates": 0, "bound": task.max_steps}  # bound: placements a design may still have

    def search(depth: int) -> bool:
        nonlocal best
        arm = task.acting_arm
        mask = _legal(task, arm)
        if not mask.any():
            return False
        log_probs = policy_log_probs(model, {OBS_KEY: task.observation(arm), MASK_KEY: mask.reshape(-1).astype(np.int8)})
        legal = np.flatnonzero(mask.reshape(-1))
        for action in legal[np.argsort(-log_probs[legal], kind="stable")][:branching]:
            if state["candidates"] >= limit or (time_limit is not None and time.perf_counter() - t0 > time_limit):
                raise _OutOfBudget
            state["candidates"] += 1
            out = task.apply({arm: task.encoding.split(int(action))[1]})
            path.append(int(action))
            bridged = out.termination == SUCCESS
            try:
                if bridged:
                    best = list(path)
                    if not fewest:
                        return True
                    state["bound"] = len(path) - 1  # from now on only designs with fewer blocks
                elif not out.terminated and depth + 1 < state["bound"]:
                    key = _state_key(task)
                    if key not in visited:
                        visited.add(key)
                        if search(depth + 1):
                            return True
            finally:
                task.undo(out)  # the task is back at this state either way (the design is in path)
            path.pop()
            if bridged:  # the other placements here would give designs as long
                return False
        return False

    try:
        search(0)
        termination = SUCCESS if best is not None else "no_candidates"
    except _OutOfBudget:
        over_time = time_limit is not None and time.perf_counter() - t0 > time_limit
        termination = SUCCESS if best is not None else ("time_limit" if over_time else "budget")
    design = best if best is not None else list(path)  # else the branch the search was on when it stopped
    node = _Node(design, 0.0, len(design))
    return _result(task, gap, node, best is not None, termination, solves0, state["candidates"], t0, [])


#: The search methods, by name (``sb3-span-enjoy --search-method``): depth first (the first design, or with
#: ``dfs_fewest`` the fewest blocks found within the budget) or a beam.
SEARCH_METHODS = ("dfs", "dfs_fewest", "beam")


def search_design(model, env, gap: int, budget: int, method: str = "dfs", width: int = 4, time_limit: float | None = None):
    """:func:`depth_first_search` (``"dfs"``, ``width`` placements per state) or :func:`policy_search`
    (``"beam"``, ``width`` designs kept)."""
    if method in ("dfs", "dfs_fewest"):
        fewest = method == "dfs_fewest"
        return depth_first_search(model, env, gap, budget=budget, branching=width, time_limit=time_limit, fewest=fewest)
    if method == "beam":
        return policy_search(model, env, gap, budget=budget, beam_width=width, time_limit=time_limit)
    raise ValueError(f"search method {method!r} is unknown; allowed: {', '.join(SEARCH_METHODS)}")


def _start(env, gap: int):
    unwrapped = env.unwrapped
    task = unwrapped.task
    if task.arms != "alternate":
        raise ValueError(f"the search plays the centralised game (arms='alternate'), the env has arms={task.arms!r}")
    gap = task.choose_gap(gap, unwrapped.np_random)  # validates it against the grid
    task.reset(gap)
    return task, gap


def _legal(task, arm: int) -> np.ndarray:
    # The env's mask of the centralised game (SpanTask's rule for alternating arms): the acting arm's placements
    mask = np.zeros((task.masks.shape[0], task.n_sub), dtype=bool)
    if task.may_place(arm):
        mask[arm] = task.placement_mask(arm)
    return mask


def _replay(task, gap: int, actions: list[int]) -> None:
    # The partial design from the bare grounds: apply() checks each release by the LP, as the env's step does
    task.reset(gap)
    for action in actions:
        arm, sub = task.encoding.split(action)
        task.apply({arm: sub})


def _state_key(task) -> tuple:
    # What the rules see of a state: the pieces (a set: placement order does not matter to statics), the support
    # of the next placement and which arm holds which piece
    pieces = task.assembly.structure.pieces

    def piece(i: int) -> tuple:
        return (pieces[i].shape.name, tuple(pieces[i].offset))

    held = tuple(sorted((arm, piece(p)) for arm, p in task.assembly.held.items()))
    return frozenset(piece(i) for i in range(len(pieces))), piece(task.last_piece), held, task.acting_arm


def _lp_solves(task) -> int:
    return int(task.assembly.model.n_solves)


def _result(task, gap, node: _Node, success: bool, termination: str, solves0: int, candidates: int, t0: float, placements):
    return SearchResult(
        gap=gap,
        actions=node.actions,
        success=success,
        blocks=node.blocks,
        lp_calls=_lp_solves(task) - solves0,
        candidates=candidates,
        seconds=time.perf_counter() - t0,
        termination=termination,
        placements=placements,
    )


__all__ = ["SEARCH_METHODS", "SearchResult", "depth_first_search", "policy_log_probs", "policy_search", "search_design"]
