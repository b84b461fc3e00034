"""Exact resumption for rl-zoo runs: atomic checkpoints with their replay buffer, and ``-i`` that continues.

Stock rl-zoo checkpoints only the model, restarts the step count at 0 on ``-i`` and loads a replay buffer
only from ``replay_buffer.pkl`` (written at the very end of a run). Three changes, made by
:class:`sb3_span.zoo.exp_manager.SpanExperimentManager`, let a run killed after a checkpoint continue exactly
from it:

* :class:`ResumableCheckpointCallback` writes ``rl_model_<N>_steps.zip`` and, for off-policy algorithms,
  ``rl_model_replay_buffer_<N>_steps.pkl``, each to a temporary file first and renamed when complete (a run
  killed mid-write never leaves a half-written checkpoint under the final name);
* loading ``-i .../rl_model_<N>_steps.zip`` also loads that checkpoint's replay buffer;
* training after ``-i`` keeps the loaded step count (``reset_num_timesteps=False``): ``-n`` adds steps.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

from stable_baselines3.common.callbacks import CheckpointCallback

from sb3_span.zoo.run_folders import CHECKPOINT


def _atomic(save, path: str) -> None:
    path = str(path)
    stem, ext = os.path.splitext(path)
    tmp = f"{stem}.partial{ext}"
    save(tmp)
    os.replace(tmp, path)


class ResumableCheckpointCallback(CheckpointCallback):
    """:class:`~stable_baselines3.common.callbacks.CheckpointCallback` that also saves the replay buffer
    (when the model has one) and never leaves half-written files under their final names.

    Only the newest ``keep_replay_buffers`` replay buffers stay on disk (a run continues from its newest
    checkpoint; older model checkpoints are kept, they are small): an experiment-2 buffer of 100,000
    transitions is 2.7 GB, and five of them per run filled the disk.
    """

    def __init__(
        self,
        save_freq: int,
        save_path: str,
        name_prefix: str = "rl_model",
        save_replay_buffer: bool = True,
        save_vecnormalize: bool = False,
        verbose: int = 0,
        keep_replay_buffers: int = 1,
    ) -> None:
        if isinstance(keep_replay_buffers, bool) or not isinstance(keep_replay_buffers, int) or keep_replay_buffers < 1:
            raise ValueError(f"keep_replay_buffers must be an integer >= 1, got {keep_replay_buffers!r}")
        super().__init__(save_freq, save_path, name_prefix, save_replay_buffer, save_vecnormalize, verbose)
        self.keep_replay_buffers = keep_replay_buffers

    def _on_step(self) -> bool:
        # SB3 calls on_step before it stores the step's transition: save once the rollout is complete
        if self.n_calls % self.save_freq == 0:
            self._due = True
        return True

    def _on_rollout_end(self) -> None:
        if getattr(self, "_due", False):
            self._due = False
            self._save()

    def _save(self) -> None:
        # replay buffer first: a model file on disk implies its buffer is complete
        if self.save_replay_buffer and getattr(self.model, "replay_buffer", None) is not None:
            # duck-typed on replay_buffer, as SB3's CheckpointCallback does: only off-policy models have it
            _atomic(
                self.model.save_replay_buffer,  # type: ignore[attr-defined]
                self._checkpoint_path("replay_buffer_", extension="pkl"),
            )
        model_path = self._checkpoint_path(extension="zip")
        _atomic(self.model.save, model_path)
        if self.verbose >= 2:
            print(f"Saving model checkpoint to {model_path}")
        if self.save_vecnormalize and (vec_normalize := self.model.get_vec_normalize_env()) is not None:
            _atomic(vec_normalize.save, self._checkpoint_path("vecnormalize_", extension="pkl"))
        self._prune_replay_buffers()
        remove_stale_partials(Path(self.save_path))

    def _prune_replay_buffers(self) -> None:
        pattern = re.compile(rf"{re.escape(self.name_prefix)}_replay_buffer_(\d+)_steps\.pkl$")
        found = sorted(
            (int(m.group(1)), path)
            for path in Path(self.save_path).glob(f"{self.name_prefix}_replay_buffer_*")
            if (m := pattern.search(path.name))
        )
        for _, path in found[: -self.keep_replay_buffers]:
            path.unlink()


def remove_stale_partials(folder: Path) -> list[Path]:
    """Delete the ``*.partial.*`` files that a killed write left in ``folder`` (a complete file of the same
    kind is written under its final name, so a leftover is never needed). :return: the files removed."""
    stale = sorted(p for p in folder.glob("*.partial.*") if p.is_file())
    for path in stale:
        path.unlink()
    return stale


def checkpoint_replay_buffer(trained_agent: str) -> Path | None:
    """The replay buffer saved with checkpoint ``trained_agent`` (``rl_model_<N>_steps.zip``), if any."""
    m = CHECKPOINT.search(str(trained_agent))
    if not m:
        return None
    path = Path(trained_agent).parent / f"rl_model_replay_buffer_{m.group(1)}_steps.pkl"
    return path if path.exists() else None
