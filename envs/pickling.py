"""Pickling and deep-copying of the envs: rebuild, then replay the episode.

An env holds a HiGHS model (the stability LP), which cannot be pickled. Like PettingZoo's ``EzPickle`` the
envs pickle their constructor arguments and build a fresh env from them; unlike it they also keep the
episode: the gap and the steps since ``reset`` are replayed, so a copy is in the same state as the
original (same structure, holds, mask, step count and random generator).
"""

from __future__ import annotations

import copy
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from sb3_span.envs.task import SpanTask


class ReplayPickle:
    """Mixin for an env with ``_start(gap)`` (begin an episode without drawing) and ``step(action)``.

    The env calls :meth:`_remember_init` first thing in ``__init__``, :meth:`_remember_reset` when an
    episode starts and :meth:`_remember_step` after every step it accepted.
    """

    _init_kwargs: dict[str, Any]
    _replay: dict[str, Any] | None
    task: SpanTask  # set by the env's ``__init__``
    _start_steps: int  # SpanningEnv: actions of the episode's start design (its reset option "actions")

    if TYPE_CHECKING:  # provided by the env this is mixed into

        def __init__(self, **kwargs: Any) -> None: ...
        def _start(self, gap: int) -> None: ...
        def step(self, action: Any) -> Any: ...

    def _remember_init(self, **kwargs: Any) -> None:
        self._init_kwargs = kwargs
        self._replay = None

    def _remember_reset(self, gap: int) -> None:
        self._replay = {"gap": int(gap), "steps": []}

    def _remember_step(self, action: Any) -> None:
        if self._replay is not None:  # accepted actions are integers (or agent -> integer): store plain ints
            self._replay["steps"].append({k: int(v) for k, v in action.items()} if isinstance(action, dict) else int(action))

    def _rng_name(self) -> str:
        return "_np_random" if hasattr(self, "_np_random") else "np_random"

    def __getstate__(self) -> dict[str, Any]:
        # Gymnasium's env keeps the seed beside the generator (np_random_seed): a copy keeps both, or reading
        # its seed would draw a new generator
        return {
            "init": self._init_kwargs,
            "replay": copy.deepcopy(self._replay),
            "training_gaps": self.task.training_gaps,
            "rng": copy.deepcopy(getattr(self, self._rng_name(), None)),
            "rng_seed": getattr(self, "_np_random_seed", None),
        }

    def __setstate__(self, state: dict[str, Any]) -> None:
        type(self).__init__(self, **state["init"])
        if state["training_gaps"] is not None:
            self.task.set_training_gaps(state["training_gaps"])
        replay = state["replay"]
        if replay is not None:
            self._start(replay["gap"])
            for action in replay["steps"]:
                self.step(action)
            if "start_steps" in replay:  # the episode began from a start design (SpanningEnv's reset option)
                self._start_steps = replay["start_steps"]
                self._replay = {**replay, "steps": list(replay["steps"])}
        setattr(self, self._rng_name(), state["rng"])
        if hasattr(self, "_np_random_seed"):
            self._np_random_seed = state.get("rng_seed")
