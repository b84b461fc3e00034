"""sb3-span: RL agents that design scaffold-free spanning structures built by two robot arms.

Importing :mod:`sb3_span` registers the Gymnasium environments but does not import torch:
the algorithms are exported lazily (``sb3_span.SACD``, ``sb3_span.MaskableA2C``), so the
simulator in :mod:`sb3_span.envs` stays usable without torch or Stable-Baselines3.
"""

from __future__ import annotations

import importlib
from pathlib import Path
from typing import Any

from sb3_span.algorithms import ALGORITHMS

__version__ = (Path(__file__).parent / "version.txt").read_text().strip()

#: class name -> module of the algorithms of this package (the rows of the one table, sb3_span.algorithms)
_LAZY = {cls: module for module, cls in ALGORITHMS.values() if module.startswith("sb3_span.")}

__all__ = ["SACD", "MaskableA2C", "__version__"]  # the names of _LAZY, written out for type checkers (tests check)


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        return getattr(importlib.import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'sb3_span' has no attribute {name!r}")


# Registration is cheap (no torch) and users expect ``import sb3_span`` to make the ids known.
from sb3_span import envs as _envs  # noqa: E402,F401
