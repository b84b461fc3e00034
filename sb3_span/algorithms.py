"""The algorithms sb3-span trains, in one table: :data:`ALGORITHMS` (the zoo's name -> where the class lives).

Reading the table imports nothing heavy: :func:`algorithm_class` imports a class when it is asked for, so
``import sb3_span`` stays free of torch. The lazy exports of :mod:`sb3_span` (``sb3_span.SACD``), the rl-zoo
plugin (:func:`sb3_span.zoo.algos.algorithm_classes`, its samplers and ``--algo`` choices) and the contract
tests (``tests/test_contracts.py``) all read it; a new algorithm is one row here.
"""

from __future__ import annotations

import importlib
from typing import Any

#: rl-zoo name (``--algo``) -> (module, class name); the rows of this package's own modules are also
#: exported lazily as ``sb3_span.<class name>``.
ALGORITHMS: dict[str, tuple[str, str]] = {
    "sacd": ("sb3_span.sacd", "SACD"),
    "a2c_mask": ("sb3_span.a2c_mask", "MaskableA2C"),
    "ppo_mask": ("sb3_contrib", "MaskablePPO"),
}


def algorithm_class(name: str) -> Any:
    """The class of the algorithm ``name`` of :data:`ALGORITHMS` (imported on first use)."""
    if name not in ALGORITHMS:
        raise ValueError(f"unknown algorithm {name!r}; allowed: {', '.join(ALGORITHMS)}")
    module, cls = ALGORITHMS[name]
    return getattr(importlib.import_module(module), cls)
