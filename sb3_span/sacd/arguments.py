"""SACD's constructor arguments, checked before the env and the networks are built (fail early)."""

from __future__ import annotations

from sb3_span.sacd.target_entropy import parse_target_entropy


def check_arguments(
    *,
    tau: float,
    gamma: float,
    target_update_interval: int,
    max_grad_norm: float | None,
    reuse_critic_q: bool,
    target_entropy: str | float,
    ent_coef: str | float,
) -> None:
    """Raise ValueError naming the first of these SACD arguments outside its allowed values."""
    if not 0.0 < tau <= 1.0:
        raise ValueError(f"tau must be in (0, 1] (1 = hard target copy), got {tau}")
    if not 0.0 <= gamma <= 1.0:
        raise ValueError(f"gamma must be in [0, 1], got {gamma}")
    if not (isinstance(target_update_interval, int) and target_update_interval >= 1):
        raise ValueError(f"target_update_interval must be an integer >= 1, got {target_update_interval!r}")
    if max_grad_norm is not None and max_grad_norm <= 0:
        raise ValueError(f"max_grad_norm must be positive or None, got {max_grad_norm}")
    if not isinstance(reuse_critic_q, bool):
        raise ValueError(f"reuse_critic_q must be True or False, got {reuse_critic_q!r}")
    parse_target_entropy(target_entropy)  # fail early on a malformed value
    check_ent_coef(ent_coef)


def check_ent_coef(ent_coef: str | float) -> None:
    """Raise ValueError unless ``ent_coef`` is 'auto', 'auto_<initial value > 0>' or a float >= 0."""
    value: object = ent_coef
    if isinstance(ent_coef, str):
        value = "1.0" if ent_coef == "auto" else (ent_coef[len("auto_") :] if ent_coef.startswith("auto_") else None)
    try:
        number = float(value)  # type: ignore[arg-type]
        # A learned alpha needs a positive initial value; a fixed one may be 0 (no entropy bonus)
        ok = not isinstance(value, bool) and (number > 0.0 if isinstance(ent_coef, str) else number >= 0.0)
    except (TypeError, ValueError):
        ok = False
    if not ok:
        raise ValueError(f"ent_coef must be 'auto', 'auto_<initial value > 0>' or a float >= 0, got {ent_coef!r}")
