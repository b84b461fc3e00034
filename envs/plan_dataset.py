"""Designs as transitions, and as a Minari dataset (the offline-RL entry point to the exact planner's designs).

:func:`demonstration_transitions` replays action sequences in the env and returns each step as a dict
``(obs, next_obs, action, reward, terminated, truncated, info)``; :func:`write_plan_dataset` stores the same
episodes as a `Minari <https://minari.farama.org>`_ dataset (one episode per gap, the gap in the episode's
``options``, the env id and kwargs in its env spec), and :func:`dataset_transitions` reads them back as the
same dicts, so ``PlanDemonstrationsCallback(dataset=...)`` fills a replay buffer from either. Datasets live
where Minari keeps them: ``$MINARI_DATASETS_PATH`` or ``~/.minari/datasets``. Minari is imported only here,
when a dataset is written or read (the ``data`` extra).
"""

from __future__ import annotations

import re
import warnings
from itertools import groupby
from typing import Any

import gymnasium as gym
import numpy as np

from sb3_span.envs.constants import SUCCESS

#: Minari's id form, ``(namespace/)name-v(version)``; ours put the env id in the middle: ``sb3span/SpanHourglass-v0/plans-v0``
DATASET_ID_FORM = "(namespace/)name-v<version>, e.g. sb3span/SpanHourglass-v0/plans-v0"
_DATASET_ID = re.compile(r"(?:[\w.-]+/)*[\w.-]+-v\d+")


def _rule_kwargs(env_kwargs: dict[str, Any] | None) -> dict[str, Any]:
    """The env kwargs without the ones a replay sets itself (rendering, what an illegal action does)."""
    return {k: v for k, v in (env_kwargs or {}).items() if k not in ("render_mode", "invalid_action")}


def demonstration_transitions(
    env_id: str, actions_by_gap: dict[int, list[int]], env_kwargs: dict[str, Any] | None = None
) -> list[dict[str, Any]]:
    """Replay action sequences in ``gymnasium.make(env_id, invalid_action="raise", **env_kwargs)``.

    :return: one dict per step with ``obs``, ``next_obs`` (Dict observations), ``action``, ``reward``,
        ``terminated``, ``truncated``, ``info`` and ``gap``
    :raises ValueError: a sequence that does not end in success there (another rule set than it was planned for)
    """
    env = gym.make(env_id, invalid_action="raise", **_rule_kwargs(env_kwargs))
    out: list[dict[str, Any]] = []
    try:
        for gap, actions in actions_by_gap.items():
            obs, _ = env.reset(options={"gap": int(gap)})
            info: dict[str, Any] = {}
            played = 0
            for i, action in enumerate(actions):
                try:
                    next_obs, reward, terminated, truncated, info = env.step(int(action))
                except gym.error.InvalidAction as exc:
                    raise ValueError(f"gap {gap}: step {i} of the plan is illegal in {env_id}: {exc}") from None
                out.append(
                    {
                        "obs": obs,
                        "next_obs": next_obs,
                        "action": int(action),
                        "reward": float(reward),
                        "terminated": bool(terminated),
                        "truncated": bool(truncated),
                        "info": info,
                        "gap": int(gap),
                    }
                )
                obs = next_obs
                played += 1
                if terminated or truncated:
                    break
            if info.get("termination") != SUCCESS or played != len(actions):
                raise ValueError(
                    f"gap {gap}: after {played} of {len(actions)} steps the plan ends in "
                    f"{info.get('termination')!r}, not in success, in {env_id}"
                )
    finally:
        env.close()
    return out


def check_dataset_id(dataset_id: str, new: bool) -> None:
    """Refuse an id Minari cannot take (``new``: also one that exists already, which Minari never overwrites)."""
    if not isinstance(dataset_id, str) or not _DATASET_ID.fullmatch(dataset_id):
        raise ValueError(f"dataset id {dataset_id!r} is not allowed; allowed: {DATASET_ID_FORM}")
    if new:
        from minari.storage import get_dataset_path

        if (get_dataset_path(dataset_id) / "data").exists():
            raise ValueError(
                f"dataset {dataset_id} exists already at {get_dataset_path(dataset_id)}; Minari never "
                "overwrites one: pick another name or version, or delete it (minari delete ID)"
            )


def write_plan_dataset(
    dataset_id: str,
    env_id: str,
    actions_by_gap: dict[int, list[int]],
    env_kwargs: dict[str, Any] | None = None,
    description: str = "",
    code: str = "",
):
    """Replay every gap's design and store the episodes as the Minari dataset ``dataset_id``.

    :param code: what wrote it (the command line; Minari's ``code_permalink``)
    :return: the new ``minari.MinariDataset``
    """
    import minari
    from minari.data_collector import EpisodeBuffer

    check_dataset_id(dataset_id, new=True)
    transitions = demonstration_transitions(env_id, actions_by_gap, env_kwargs)
    episodes = []
    for k, (gap, group) in enumerate(groupby(transitions, key=lambda t: t["gap"])):  # each gap's steps in a row
        steps = list(group)
        observations = {key: [steps[0]["obs"][key], *(s["next_obs"][key] for s in steps)] for key in steps[0]["obs"]}
        episodes.append(
            EpisodeBuffer(
                id=k,
                options={"gap": gap},
                observations=observations,
                actions=[s["action"] for s in steps],
                rewards=[s["reward"] for s in steps],
                terminations=[s["terminated"] for s in steps],
                truncations=[s["truncated"] for s in steps],
                infos={},
            )
        )
    env = gym.make(env_id, **_rule_kwargs(env_kwargs))
    with warnings.catch_warnings():  # no author e-mail to give: Minari's reminder would print on every write
        warnings.filterwarnings("ignore", message="`author_email` is set to None", category=UserWarning)
        return minari.create_dataset_from_buffers(
            dataset_id,
            episodes,
            env=env,
            eval_env=env.spec,
            algorithm_name="sb3-span exact planner (fewest blocks, max margin)",
            author="sb3-span",
            code_permalink=code or "sb3-span",
            description=description
            or f"The exact planner's fewest-block design of each gap of {env_id}: one episode per gap (the gap in the "
            "episode's options), replayed in the env.",
        )


def dataset_transitions(dataset_id: str, gaps: list[int] | None = None) -> tuple[str, dict[str, Any], list[dict[str, Any]]]:
    """Read a dataset written by :func:`write_plan_dataset` back as transitions.

    :param gaps: keep only these gaps' episodes (default: all)
    :return: (env id, env kwargs, one dict per step as :func:`demonstration_transitions` returns them, without ``info``)
    :raises ValueError: a bad id, no such dataset, a gap it does not hold
    """
    import minari

    check_dataset_id(dataset_id, new=False)
    try:
        dataset = minari.load_dataset(dataset_id)
    except FileNotFoundError:
        raise ValueError(
            f"no Minari dataset {dataset_id} here; write one with sb3-span-plan --minari "
            f"{dataset_id}, or list them with minari list local"
        ) from None
    spec = dataset.env_spec
    if spec is None:
        raise ValueError(f"dataset {dataset_id} has no env spec: it was not written by sb3-span-plan --minari")
    metadata = list(dataset.storage.get_episode_metadata(dataset.episode_indices))
    gap_of = {int(m["id"]): int(m.get("options", {}).get("gap", -1)) for m in metadata}
    held = sorted(set(gap_of.values()))
    if gaps is not None and set(gaps) - set(held):
        raise ValueError(
            f"dataset {dataset_id} holds no episode of gap {sorted(set(gaps) - set(held))[0]}; "
            f"allowed: {', '.join(map(str, held))}"
        )
    out: list[dict[str, Any]] = []
    for episode in dataset.iterate_episodes():
        gap = gap_of[int(episode.id)]
        if gaps is not None and gap not in gaps:
            continue
        obs = episode.observations
        for t in range(len(episode.actions)):
            out.append(
                {
                    "obs": _at(obs, t),
                    "next_obs": _at(obs, t + 1),
                    "action": int(episode.actions[t]),
                    "reward": float(episode.rewards[t]),
                    "terminated": bool(episode.terminations[t]),
                    "truncated": bool(episode.truncations[t]),
                    "gap": gap,
                }
            )
    return spec.id, dict(spec.kwargs), out


def _at(observations: Any, t: int) -> Any:
    if isinstance(observations, dict):
        return {k: np.asarray(v[t]) for k, v in observations.items()}
    return np.asarray(observations[t])
