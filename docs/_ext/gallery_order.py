"""Sphinx-gallery sort key: the tutorials in their numbered order, whatever their file names.

Tutorials 2, 3 and 5 are written later; until their files exist they are simply absent. A file not listed
here goes after the listed ones, alphabetically.
"""

from __future__ import annotations

from pathlib import Path

#: Tutorial file -> position in the gallery (the numbers of the tutorials' titles).
ORDER = {
    "plot_build_an_arch.py": 1,
    "plot_train_sacd.py": 2,
    "plot_compare_algorithms.py": 3,
    "plot_two_decentralised_arms.py": 4,
    "plot_fabrication.py": 5,
    "plot_live_load.py": 6,
    "plot_exact_planner.py": 7,
}


class TutorialOrder:
    """``within_subsection_order`` for sphinx-gallery (instantiated with the source folder)."""

    def __init__(self, src_dir: str) -> None:
        self.src_dir = src_dir

    def __call__(self, filename: str) -> tuple[int, str]:
        name = Path(filename).name
        return ORDER.get(name, len(ORDER) + 1), name

    def __repr__(self) -> str:  # sphinx-gallery hashes the config through repr()
        return f"<{self.__class__.__name__}>"
