"""rl-zoo's ``ExperimentManager`` extended for sb3-span by subclassing (installed by name in ``rl_zoo3.train``).

What it changes, and why:

* checkpoints are :class:`~sb3_span.zoo.resume.ResumableCheckpointCallback` (atomic, with the replay buffer);
* ``-i .../rl_model_<N>_steps.zip`` also loads that checkpoint's replay buffer, and training after ``-i``
  keeps the loaded step count (``-n`` adds steps), so a killed run continues exactly;
* Ctrl-C still saves the model (as rl-zoo does) and then raises :class:`TrainingInterrupted`, so the command
  exits non-zero and a script that checks ``$?`` does not take an interrupted run for a finished one;
* ``-optimize`` leaves no model-less run folder behind (rl-zoo's set-up makes one for a monitor file);
* evaluation during training and in Optuna trials passes action masks to models that take them.
"""

from __future__ import annotations

import inspect
import shutil
import sys
from pathlib import Path
from typing import Any

import rl_zoo3.exp_manager
import rl_zoo3.train
from rl_zoo3.exp_manager import ExperimentManager
from sb3_contrib.common.maskable.callbacks import MaskableEvalCallback

from sb3_span.zoo.resume import ResumableCheckpointCallback, checkpoint_replay_buffer, remove_stale_partials
from sb3_span.zoo.run_folders import CHECKPOINT


class TrainingInterrupted(KeyboardInterrupt):
    """Ctrl-C during training, raised after the model was saved; carries the steps done and the save path."""

    def __init__(self, steps: int, save_path: str) -> None:
        super().__init__(f"interrupted at {steps} steps; model saved in {save_path}")
        self.steps, self.save_path = steps, save_path


def accepts_masks(model) -> bool:
    return "action_masks" in inspect.signature(model.predict).parameters


class MaskAwareEvalCallback(MaskableEvalCallback):
    """rl-zoo's ``EvalCallback``, masked when the model takes masks (decided when training starts), so stock
    rl-zoo algorithms keep working."""

    def _init_callback(self) -> None:
        super()._init_callback()
        self.use_masking = accepts_masks(self.model)


class MaskAwareTrialEvalCallback(MaskAwareEvalCallback):
    """rl-zoo's ``TrialEvalCallback`` (Optuna reporting and pruning) on the mask-aware evaluation."""

    def __init__(
        self,
        eval_env,
        trial,
        n_eval_episodes: int = 5,
        eval_freq: int = 10000,
        deterministic: bool = True,
        verbose: int = 0,
        best_model_save_path: str | None = None,
        log_path: str | None = None,
    ) -> None:
        super().__init__(
            eval_env=eval_env,
            n_eval_episodes=n_eval_episodes,
            eval_freq=eval_freq,
            deterministic=deterministic,
            verbose=verbose,
            best_model_save_path=best_model_save_path,
            log_path=log_path,
        )
        self.trial = trial
        self.eval_idx = 0
        self.is_pruned = False

    def _on_step(self) -> bool:
        if self.eval_freq > 0 and self.n_calls % self.eval_freq == 0:
            super()._on_step()
            self.eval_idx += 1
            self.trial.report(self.last_mean_reward, self.eval_idx)
            if self.trial.should_prune():
                self.is_pruned = True
                return False
        return True


class SpanExperimentManager(ExperimentManager):
    """:class:`rl_zoo3.exp_manager.ExperimentManager` with resumable runs and honest interrupts (module doc)."""

    interrupted = False

    def hyperparameters_optimization(self) -> None:
        try:
            super().hyperparameters_optimization()
        finally:
            _remove_model_less_run_folder(Path(self.save_path))

    def _load_pretrained_agent(self, hyperparams: dict[str, Any], env):
        model = super()._load_pretrained_agent(hyperparams, env)
        buffer = checkpoint_replay_buffer(self.trained_agent)
        if buffer is not None and hasattr(model, "load_replay_buffer"):
            print(f"Loading replay buffer {buffer}")
            model.load_replay_buffer(str(buffer))
        elif hasattr(model, "load_replay_buffer") and CHECKPOINT.search(str(self.trained_agent)):
            # only the newest checkpoints keep their buffer: an older one continues with an empty buffer
            print(
                f"sb3-span-train: warning: no replay buffer beside {self.trained_agent} (only the newest "
                f"checkpoints keep theirs): training continues from step {model.num_timesteps} with an empty "
                "replay buffer",
                file=sys.stderr,
            )
        remove_stale_partials(Path(self.trained_agent).parent)
        return model

    def learn(self, model) -> None:
        """rl-zoo's ``learn`` (without its ARS special case), keeping the step count after ``-i`` and noting
        a Ctrl-C so :meth:`save_trained_model` can report it."""
        kwargs: dict[str, Any] = {}
        if self.log_interval > -1:
            kwargs["log_interval"] = self.log_interval
        elif self.log_interval < -1:
            kwargs["log_interval"] = None
        if self.callbacks:
            kwargs["callback"] = self.callbacks
        try:
            model.learn(self.n_timesteps, reset_num_timesteps=not self.continue_training, **kwargs)
        except KeyboardInterrupt:
            self.interrupted = True  # the model is saved next, as rl-zoo does
        finally:
            if self.callbacks:
                self.callbacks[0].on_training_end()
            try:
                model.env.close()
            except EOFError:
                pass

    def save_trained_model(self, model) -> None:
        super().save_trained_model(model)
        if self.interrupted:
            raise TrainingInterrupted(int(model.num_timesteps), self.save_path)


def _remove_model_less_run_folder(path: Path) -> None:
    """A study trains no run of its own, but rl-zoo's set-up made ``<env>_<N>/`` with an episode-less monitor
    file; left behind, ``sb3-span-enjoy`` would take it for the latest run and find no model."""
    if path.is_dir() and all(p.is_dir() or p.name.endswith(".monitor.csv") for p in path.rglob("*")):
        shutil.rmtree(path)


def install() -> None:
    """Make ``rl_zoo3.train`` use :class:`SpanExperimentManager`, and its set-up the resumable checkpoints and
    the mask-aware evaluation callbacks
    (name substitution in rl-zoo's modules, as its SBX guide does for algorithms; idempotent)."""
    # mypy forbids rebinding an imported class name; rebinding it is the point (rl-zoo has no plugin hook)
    rl_zoo3.train.ExperimentManager = SpanExperimentManager  # type: ignore[misc]
    rl_zoo3.exp_manager.CheckpointCallback = ResumableCheckpointCallback  # type: ignore[misc]
    rl_zoo3.exp_manager.EvalCallback = MaskAwareEvalCallback  # type: ignore[misc]
    # not a TrialEvalCallback subclass (built on the masked evaluation instead), but takes the same arguments
    rl_zoo3.exp_manager.TrialEvalCallback = MaskAwareTrialEvalCallback  # type: ignore[misc, assignment]
