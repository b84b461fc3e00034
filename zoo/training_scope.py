"""What an evaluation asks that an agent was not trained on (issue #27 item 6): one line for
``sb3-span-enjoy`` and the experiment reports to print."""

from __future__ import annotations

import json
from typing import Any

from sb3_span.envs.registration import ENV_IDS, task_defaults


def outside_training(env_id: str, trained: dict[str, Any], asked: dict[str, Any], gaps: list[int]) -> str | None:
    """One line naming what an evaluation asks that the agent was not trained on, or None.

    :param trained: the env kwargs the run was trained with (:func:`saved_env_kwargs`); a key it lacks had the
        env id's registered default, else :class:`~sb3_span.envs.task.SpanTask`'s
    :param asked: the env kwargs of the evaluation (``--env-kwargs``)
    :param gaps: the gaps the evaluation plays
    """

    def trained_value(key: str) -> Any:
        return trained.get(key, ENV_IDS.get(env_id, {}).get(key, task_defaults().get(key)))

    def same(a: Any, b: Any) -> bool:  # YAML gives lists where the command line gives tuples
        plain = lambda v: json.dumps(v, sort_keys=True, default=repr)  # noqa: E731
        return plain(a) == plain(b)

    parts = [
        f"{k}={v!r} (trained with {trained_value(k)!r})" for k, v in sorted(asked.items()) if not same(v, trained_value(k))
    ]
    lo, hi = trained_value("gap_range")
    outside = [g for g in gaps if not lo <= g <= hi]
    if outside:
        parts.insert(0, f"gaps {outside} (trained on gaps {lo}-{hi})")
    return "outside the agent's training: " + "; ".join(parts) if parts else None
