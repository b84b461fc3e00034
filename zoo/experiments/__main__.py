"""``python -m sb3_span.zoo.experiments``: the ``sb3-span-experiment`` command line."""

from sb3_span.zoo.experiments.cli import main

raise SystemExit(main())
