"""Centralised teacher, decentralised students: DAgger distillation of a centralised SACD into one policy per arm.

Centralised training, decentralised execution. The teacher is a model of the Gymnasium env (one agent
that drives both arms turn by turn); it has learnt the hand-over that independent learners never find
(paper section 4.1: decentralised success 0 on gaps 3-5). At run time each arm acts alone, from its own
observation of ``span_parallel_v0`` (the grid with its own ``turn`` plane): the student policy, shared by both
arms, must infer from that observation alone whether it is its turn to place (the other arm holds the
newest block, :attr:`~sb3_span.envs.task.SpanTask.turn_arm`) or to keep holding, and where to place.

Training is DAgger (Ross, Gordon and Bagnell 2011): every iteration plays ``steps_per_iteration`` joint steps
in which each step is the teacher's joint action with probability ``beta`` and the students' greedy one
otherwise (``beta`` starts at 1 and is multiplied by ``beta_decay`` per iteration; with ``teacher_sampling``
the teacher's placements are drawn from its policy, and with ``random_placement`` a step is, with that
probability, a uniformly random legal placement of the arm whose turn it is: both spread the visited states
beyond the teacher's own paths, as DART's noise does, Laskey et al. 2017, while the labels stay its greedy
choices), labels every visited state of both
arms with the teacher's decentralised answer (:class:`CentralisedTeacher`), adds them to the data set and
fits the student by masked cross-entropy on the whole set. After each iteration the student is played
greedily once per gap; those evaluation episodes are not training data and are not counted as steps.
"""

from __future__ import annotations

import copy
import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import torch as th

from sb3_span.common.evaluation import parallel_episode
from sb3_span.common.masking import masked_action
from sb3_span.envs.constants import MASK_KEY, OBS_KEY
from sb3_span.marl.independent import write_manifest

AGENT_PREFIX = "arm_"


class CentralisedTeacher:
    """The decentralised labels of a centralised model, read off the parallel env's game state.

    The arm whose turn it is (:attr:`SpanTask.turn_arm`) gets the teacher's placement for that arm, seen as
    the Gymnasium env would show it (the grid with that arm's ``turn`` plane, the mask of that arm's
    placements); the other arm gets *keep holding*.

    :param model: a model of the Gymnasium env of the same task (``Discrete(2 * n_sub)`` actions)
    :param n_sub: placements per arm (``raw_env.task.n_sub``)
    """

    def __init__(self, model, n_sub: int) -> None:
        n = int(model.action_space.n)
        if n != 2 * n_sub:
            raise ValueError(
                f"the teacher has {n} actions; a centralised model of this task has 2 * {n_sub} = {2 * n_sub}: "
                "train it on the Gymnasium env with the same task kwargs"
            )
        self.model, self.n_sub = model, n_sub

    def actions(self, env, deterministic: bool = True) -> dict[str, int]:
        """The teacher's action for every live agent of ``env`` (a ``span_parallel_v0`` raw env).

        :param env: the parallel env, in the state to label
        :param deterministic: the teacher's greedy placement (True) or one sampled from its policy
        :return: agent -> action
        """
        task = env.task
        arm = task.turn_arm
        mask = np.zeros(2 * self.n_sub, dtype=bool)
        mask[arm * self.n_sub : (arm + 1) * self.n_sub] = task.masks[arm]  # that arm's legal placements
        keep = env.keep_holding
        out = {a: keep for a in env.agents}
        if mask.any():  # no placement at all: a dead end, which the env ends on this very step
            obs = {OBS_KEY: task.observation(arm), MASK_KEY: mask.astype(np.int8)}
            action = masked_action(self.model, obs, mask, deterministic=deterministic)
            out[f"{AGENT_PREFIX}{arm}"] = action - arm * self.n_sub
        return out


class TeacherDistillation:
    """DAgger from a :class:`CentralisedTeacher` into one student policy shared by both arms.

    :param env: a ``span_parallel_v0`` raw env
    :param student: an SB3 model of one arm's spaces whose ``policy.actor`` is an sb3-span masked actor
        (e.g. :class:`~sb3_span.SACD` built on :class:`~sb3_span.marl.independent.AgentSpaceEnv`); only the
        actor is trained
    :param teacher: the labeller
    :param steps_per_iteration: joint env steps collected per DAgger iteration
    :param gradient_steps: minibatch updates of the student per iteration
    :param batch_size: minibatch size
    :param learning_rate: Adam step size of the student's actor
    :param beta_decay: the teacher's share of the acting is ``beta_decay ** iteration``
    :param teacher_sampling: the teacher acts by sampling its policy (True) or greedily (False)
    :param random_placement: probability that a collected step is a uniformly random legal placement of the
        arm whose turn it is (the other keeps holding) instead of the teacher's or students' joint action
    :param callback: ``callback(runner, infos)`` when a training episode ends, as for IndependentLearners
    """

    def __init__(
        self,
        env,
        student,
        teacher: CentralisedTeacher,
        steps_per_iteration: int = 2000,
        gradient_steps: int = 300,
        batch_size: int = 256,
        learning_rate: float = 1e-3,
        beta_decay: float = 0.5,
        teacher_sampling: bool = True,
        random_placement: float = 0.0,
        callback: Callable[[TeacherDistillation, dict], None] | None = None,
    ) -> None:
        for name, value in (
            ("steps_per_iteration", steps_per_iteration),
            ("gradient_steps", gradient_steps),
            ("batch_size", batch_size),
        ):
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"{name}={value!r} must be an integer >= 1")
        for name, share in (("beta_decay", beta_decay), ("random_placement", random_placement)):
            if isinstance(share, bool) or not isinstance(share, (int, float)) or not 0.0 <= share <= 1.0:
                raise ValueError(f"{name}={share!r} must lie in [0, 1]")
        if not isinstance(teacher_sampling, bool):
            raise ValueError(f"teacher_sampling={teacher_sampling!r} must be True or False")
        if not learning_rate > 0:
            raise ValueError(f"learning_rate={learning_rate!r} must be > 0")
        self.env, self.student, self.teacher, self.callback = env, student, teacher, callback
        self.steps_per_iteration, self.gradient_steps, self.batch_size = steps_per_iteration, gradient_steps, batch_size
        self.beta_decay, self.teacher_sampling, self.random_placement = beta_decay, teacher_sampling, random_placement
        self.eval_env = copy.deepcopy(env)  # greedy evaluations leave the training episode in progress alone
        self.actor = student.policy.actor
        self.optimizer = th.optim.Adam(self.actor.parameters(), lr=learning_rate)
        self.num_timesteps = 0
        self.episodes = 0
        self.iteration = 0
        self._obs: list[np.ndarray] = []
        self._masks: list[np.ndarray] = []
        self._labels: list[int] = []
        self.evaluations: list[dict[str, Any]] = []  # one row per iteration: steps, beta, loss, greedy success per gap

    # ------------------------------------------------------------------ training
    def learn(self, total_timesteps: int, seed: int | None = None) -> TeacherDistillation:
        """Run DAgger iterations until ``total_timesteps`` joint env steps have been played."""
        if isinstance(total_timesteps, bool) or not isinstance(total_timesteps, int) or total_timesteps < 1:
            raise ValueError(f"total_timesteps={total_timesteps!r} must be an integer >= 1")
        rng = np.random.default_rng(seed)
        obs, _ = self.env.reset(seed=seed)
        while self.num_timesteps < total_timesteps:
            beta = self.beta_decay**self.iteration
            obs = self._collect(obs, min(self.steps_per_iteration, total_timesteps - self.num_timesteps), beta, rng)
            loss = self._fit(rng)
            self.evaluations.append(
                {
                    "steps": self.num_timesteps,
                    "iteration": self.iteration,
                    "beta": beta,
                    "loss": loss,
                    "samples": len(self._labels),
                    "success": self.evaluate(),
                }
            )
            self.iteration += 1
        return self

    def _collect(self, obs, steps: int, beta: float, rng: np.random.Generator):
        env = self.env
        for _ in range(steps):
            labels = self.teacher.actions(env)
            for agent in env.agents:
                self._obs.append(obs[agent][OBS_KEY])
                self._masks.append(obs[agent][MASK_KEY])
                self._labels.append(labels[agent])
            actions = self._behaviour(obs, labels, beta, rng)
            obs, _, terms, truncs, infos = env.step(actions)
            self.num_timesteps += 1
            if all(terms.values()) or all(truncs.values()):
                self.episodes += 1
                if self.callback is not None:
                    self.callback(self, infos)
                obs, _ = env.reset()
        return obs

    def _behaviour(self, obs, labels: dict[str, int], beta: float, rng: np.random.Generator) -> dict[str, int]:
        """The joint action that is played: a random placement, the teacher's, or the students'."""
        env = self.env
        turn = f"{AGENT_PREFIX}{env.task.turn_arm}"
        placements = np.flatnonzero(obs[turn][MASK_KEY][:-1])
        if self.random_placement and len(placements) and rng.random() < self.random_placement:
            return {a: int(rng.choice(placements)) if a == turn else env.keep_holding for a in env.agents}
        if rng.random() >= beta:
            return self.predict(obs)
        return self.teacher.actions(env, deterministic=False) if self.teacher_sampling else labels

    def _fit(self, rng: np.random.Generator) -> float:
        """Masked cross-entropy of the student's actor on the data set; :return: the mean loss of the last tenth."""
        obs, masks, labels = np.stack(self._obs), np.stack(self._masks), np.asarray(self._labels)
        device = self.actor.device
        self.actor.set_training_mode(True)
        losses = []
        for _ in range(self.gradient_steps):
            idx = rng.integers(len(labels), size=min(self.batch_size, len(labels)))
            batch = {OBS_KEY: th.as_tensor(obs[idx], device=device).float(), MASK_KEY: th.as_tensor(masks[idx], device=device)}
            valid = self.actor.valid_actions(batch)
            log_probs = self.actor.action_log_probs(batch, valid)
            target = th.as_tensor(labels[idx], device=device)
            loss = -log_probs.gather(1, target[:, None]).mean()
            self.optimizer.zero_grad()
            loss.backward()
            self.optimizer.step()
            losses.append(loss.item())
        self.actor.set_training_mode(False)
        return float(np.mean(losses[-max(1, len(losses) // 10) :]))

    # ------------------------------------------------------------------ acting
    def predict(self, observations: dict[str, dict[str, np.ndarray]], deterministic: bool = True) -> dict[str, int]:
        """Each arm's action from its own observation (the decentralised execution)."""
        return {a: masked_action(self.student, o, deterministic=deterministic) for a, o in observations.items()}

    def evaluate(self) -> dict[str, bool]:
        """:return: gap -> greedy success of the student, one episode per gap (the env is deterministic)."""
        env = self.eval_env
        lo, hi = env.task.gap_range
        out = {}
        for gap in range(lo, hi + 1):
            out[str(gap)] = bool(parallel_episode(env, self.predict, gap)["is_success"])
        return out

    # ------------------------------------------------------------------ persistence
    def save(self, folder: str | Path, model_name: str, **manifest: Any) -> Path:
        """Save the student (``<folder>/<model_name>.zip``), the per-iteration evaluations and, last, the manifest."""
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        self.student.save(folder / f"{model_name}.zip")
        (folder / "evaluations.json").write_text(json.dumps(self.evaluations, indent=1))
        info = {"mode": "distil", "algo": type(self.student).__name__, "num_timesteps": self.num_timesteps, **manifest}
        write_manifest(folder, info)
        return folder


def copy_shared_layers(teacher, student) -> list[str]:
    """Start the student's actor from the teacher's: every parameter of equal name and shape (the features
    extractor and the hidden layers; not the output layer, whose action set differs). :return: the names copied."""
    source = teacher.policy.actor.state_dict()
    target = student.policy.actor.state_dict()
    copied = [k for k, v in source.items() if k in target and target[k].shape == v.shape]
    student.policy.actor.load_state_dict({**target, **{k: source[k] for k in copied}})
    return copied
