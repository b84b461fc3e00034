"""SACD's ``target_entropy`` argument: a per-state scale of log(number of valid actions), or absolute nats."""

from __future__ import annotations

import math

#: Per-state target-entropy scale used by ``target_entropy="auto"``. CleanRL uses 0.89 and reports the
#: paper's 0.98 as less stable; with few valid actions a high scale forces near-uniform play.
DEFAULT_TARGET_ENTROPY_SCALE = 0.89


def parse_target_entropy(target_entropy: str | float) -> tuple[str, float]:
    """
    Parse SACD's ``target_entropy`` argument.

    :param target_entropy: ``'auto'``, ``'auto_<scale>'`` (scale in (0, 1]: a scale <= 0 would drive the
        temperature to 0, i.e. no entropy regularisation at all) or a finite float (absolute nats)
    :return: ``("scale", s)`` for a per-state target s * log(n_valid), or ``("absolute", value)``
    """
    allowed = "'auto', 'auto_<scale>' with scale in (0, 1] (per-state scale * log(n_valid)) or a float (absolute nats)"
    if isinstance(target_entropy, str):
        if target_entropy == "auto":
            return "scale", DEFAULT_TARGET_ENTROPY_SCALE
        if target_entropy.startswith("auto_"):
            try:
                scale = float(target_entropy[len("auto_") :])
            except ValueError:
                scale = float("nan")
            if 0.0 < scale <= 1.0:
                return "scale", scale
        raise ValueError(f"target_entropy must be {allowed}, got {target_entropy!r}")
    if isinstance(target_entropy, bool) or not isinstance(target_entropy, (int, float)):
        raise ValueError(f"target_entropy must be {allowed}, got {target_entropy!r}")
    if not math.isfinite(target_entropy):
        raise ValueError(f"target_entropy must be {allowed}; a float must be finite, got {target_entropy!r}")
    return "absolute", float(target_entropy)
