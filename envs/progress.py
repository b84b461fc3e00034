"""Progress bars for long silent steps (planning, evaluating a report, fabricating), in a terminal only.

tqdm draws on stderr when stderr is a terminal; in a log file, a pipe or a test the bars are off, so output
there stays exactly what it was.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Iterable, Iterator
from typing import TypeVar

from tqdm import tqdm

T = TypeVar("T")


def in_terminal() -> bool:
    """Whether a bar would be seen (stderr is a terminal)."""
    return sys.stderr.isatty()


def progress(items: Iterable[T], desc: str, total: int | None = None, unit: str = "it") -> Iterator[T]:
    """``items`` with a tqdm bar named ``desc`` in a terminal, else ``items`` as they are."""
    if not in_terminal():
        yield from items
        return

    yield from tqdm(items, desc=desc, total=total, unit=unit, leave=False, file=sys.stderr)


def counter(desc: str, unit: str) -> Callable[[int, int | None], None] | None:
    """A callback ``(done, total)`` that moves one tqdm bar to ``done`` (closing it at ``total``), or None outside a
    terminal (callers skip calling it)."""
    if not in_terminal():
        return None

    bar = tqdm(desc=desc, unit=unit, leave=False, file=sys.stderr)

    def update(done: int, total: int | None = None) -> None:
        if total is not None and bar.total != total:
            bar.total = total
        bar.update(done - bar.n)
        if total is not None and done >= total:
            bar.close()

    return update
