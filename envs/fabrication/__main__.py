"""``python -m sb3_span.envs.fabrication STRUCTURE.json ...`` (same as ``sb3-span-fabricate``)."""

import sys

from sb3_span.envs.fabrication.cli import main

sys.exit(main())
