"""Acting-only SACD saves: the policy weights that ``predict`` uses, without the twin critics.

A shipped agent keeps only the actor and its features extractor (:func:`acting_only_policy_state`);
:meth:`sb3_span.sacd.SACD.set_parameters` loads such a state and then refuses to learn.
"""

from __future__ import annotations

import torch as th

#: The policy's state-dict prefixes that acting does not need: the twin critics and their target.
CRITIC_PREFIXES = ("critic.", "critic_target.")


def acting_only_policy_state(policy_state: dict[str, th.Tensor]) -> dict[str, th.Tensor]:
    """The entries of a SACD policy's ``state_dict`` that ``predict`` uses (the actor and its extractor)."""
    return {key: value for key, value in policy_state.items() if not key.startswith(CRITIC_PREFIXES)}


def is_acting_only(policy_state: dict[str, th.Tensor]) -> bool:
    """Whether a policy ``state_dict`` holds no critic entry (an acting-only save)."""
    return not any(key.startswith(CRITIC_PREFIXES) for key in policy_state)


def check_acting_only_fit(policy_state: dict[str, th.Tensor], full_state: dict[str, th.Tensor]) -> None:
    """Raise ValueError unless ``policy_state`` holds exactly the acting-only entries of ``full_state``."""
    expected = set(acting_only_policy_state(full_state))
    if set(policy_state) != expected:
        missing, unexpected = sorted(expected - set(policy_state)), sorted(set(policy_state) - expected)
        raise ValueError(
            f"acting-only SACD weights do not fit this policy: missing {missing[:5]}, unexpected {unexpected[:5]}"
        )
