"""Self-imitation: the agent's own successful designs go back into the replay buffer, from the bare grounds.

A success reached from a restart (:class:`~sb3_span.common.restarts.SelfRestartWrapper`) lies in the buffer only
from its start design on; the steps that built that start design were played in another episode, which went
elsewhere. :class:`SelfImitationCallback` replays each new successful action sequence from the bare grounds in a
copy of the training env and adds its transitions ``repeats`` times (the machinery of the planner demonstrations,
:func:`~sb3_span.common.demonstrations.add_transitions`, fed by the agent itself; Oh et al. 2018, and Go-Explore's
robustification phase), while the gap's success rate from the bare grounds is below ``below``. Nothing comes from
the planner.

In an rl-zoo hyperparameter file::

    callback:
      - sb3_span.common.self_imitation.SelfImitationCallback:
          repeats: 4
"""

from __future__ import annotations

from typing import Any

from stable_baselines3.common.callbacks import BaseCallback

from sb3_span.common.demonstrations import add_transitions
from sb3_span.common.restarts import EPISODE_ACTIONS_KEY
from sb3_span.common.success_rate import updated_rate
from sb3_span.envs.plan_dataset import demonstration_transitions


class SelfImitationCallback(BaseCallback):
    """Adds the agent's own new successful designs to the replay buffer (module doc).

    :param repeats: copies of each design's transitions
    :param below: only while the gap's success rate from the bare grounds is below this
    :param ema: weight of the newest episode in that rate
    """

    def __init__(self, repeats: int = 4, below: float = 0.8, ema: float = 0.05, verbose: int = 0) -> None:
        super().__init__(verbose)
        if isinstance(repeats, bool) or not isinstance(repeats, int) or repeats < 1:
            raise ValueError(f"repeats={repeats!r} must be an integer >= 1")
        for name, value in (("below", below), ("ema", ema)):
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not 0 < value <= 1:
                raise ValueError(f"{name}={value!r} must be a number in (0, 1]")
        self.repeats, self.below, self.ema = repeats, float(below), float(ema)
        self.success: dict[int, float] = {}
        self._added: dict[tuple[int, ...], int] = {}  # design -> step it was added at
        self.n_designs = 0
        self.n_transitions = 0
        self._spec: tuple[str, dict[str, Any]] | None = None

    def _on_training_start(self) -> None:
        spec = self.training_env.get_attr("spec")[0]
        if spec is None:
            raise ValueError("SelfImitationCallback needs a training env made by gymnasium.make (it has no spec)")
        self._spec = (spec.id, dict(spec.kwargs))

    def _on_step(self) -> bool:
        for done, info in zip(self.locals["dones"], self.locals["infos"], strict=False):
            if not done or "gap" not in info:
                continue
            gap, success = int(info["gap"]), bool(info.get("is_success"))
            if not info.get("start_steps", 0):
                self.success[gap] = updated_rate(self.success.get(gap, 0.0), success, self.ema)
            if success and EPISODE_ACTIONS_KEY in info and self.success.get(gap, 0.0) < self.below:
                self._imitate(gap, tuple(int(a) for a in info[EPISODE_ACTIONS_KEY]))
        return True

    def _imitate(self, gap: int, actions: tuple[int, ...]) -> None:
        buffer_size = int(getattr(self.model, "buffer_size", 0))
        added_at = self._added.get((gap, *actions))
        if added_at is not None and self.num_timesteps - added_at < buffer_size:  # its copies are still there
            return
        assert self._spec is not None  # set when training starts
        env_id, env_kwargs = self._spec
        transitions = demonstration_transitions(env_id, {gap: list(actions)}, env_kwargs)
        self.n_transitions += add_transitions(self.model, transitions * self.repeats)
        self.n_designs += 1
        self._added[(gap, *actions)] = self.num_timesteps
        self.logger.record("span/self_imitation_designs", self.n_designs)
        self.logger.record("span/self_imitation_transitions", self.n_transitions)
        if self.verbose:
            print(f"SelfImitationCallback: gap {gap}, {len(actions)} steps, {self.repeats} copies")
