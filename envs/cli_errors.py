"""One error boundary for every console script, and the checks of output paths made before any work starts.

:func:`error_boundary` wraps a script's ``main``: a file that cannot be read or written (``OSError``), text
that is not UTF-8, a broken JSON or YAML file, a ``MemoryError`` and a ``ValueError`` raised by this project's
own code become one line ``sb3-span-X: error: ...`` and exit status 2. Anything else, a ``ValueError`` raised
inside a library included, is a bug and keeps its traceback. Torch-free (``sb3-span-check`` and the planner
use it), and it imports neither YAML nor the zoo: a YAML error is recognised only where YAML was loaded.
"""

from __future__ import annotations

import functools
import json
import sys
import traceback
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TypeVar

Main = TypeVar("Main", bound=Callable[..., int])

#: Packages whose ``ValueError`` is a message to the user (those of other libraries are bugs: traceback).
PROJECT_PACKAGES = ("sb3_span", "sb3_span.envs", "sb3_span.zoo")
#: Image formats the figure writers accept (matplotlib's common vector and raster formats).
FIGURE_SUFFIXES = (".png", ".pdf", ".svg")


def error_boundary(prog: str) -> Callable[[Main], Main]:
    """Decorate a console script's ``main(argv) -> int`` so that user errors end as one line and exit 2."""

    def decorate(main: Main) -> Main:
        @functools.wraps(main)
        def guarded(*args, **kwargs) -> int:
            try:
                return main(*args, **kwargs)
            except MemoryError:
                print(f"{prog}: error: out of memory: the input is too large for this machine", file=sys.stderr)
            except (OSError, UnicodeError, json.JSONDecodeError) as exc:
                print(f"{prog}: error: {describe(exc)}", file=sys.stderr)
            except Exception as exc:
                if not (_is_yaml_error(exc) or (isinstance(exc, ValueError) and raised_by_project(exc))):
                    raise
                print(f"{prog}: error: {describe(exc)}", file=sys.stderr)
            return 2

        return guarded  # type: ignore[return-value]

    return decorate


def describe(exc: BaseException) -> str:
    """One line for ``exc``: an ``OSError`` as ``PATH: reason``, a decoding error with its byte, else its text."""
    if isinstance(exc, OSError) and exc.strerror:
        where = exc.filename if exc.filename is not None else ""
        return f"{where}: {exc.strerror.lower()}" if where else exc.strerror.lower()
    if isinstance(exc, UnicodeDecodeError):
        return f"the input is not UTF-8 text ({exc.reason} at byte {exc.start})"
    if isinstance(exc, json.JSONDecodeError):
        return f"not valid JSON: {exc.msg} (line {exc.lineno}, column {exc.colno})"
    text = " ".join(str(exc).split()) or type(exc).__name__
    return text if not _is_yaml_error(exc) else f"not valid YAML: {text}"


def raised_by_project(exc: BaseException) -> bool:
    """Whether ``exc`` was raised by this project's code (the innermost frame of its traceback)."""
    frames = traceback.extract_tb(exc.__traceback__)
    if not frames:
        return False
    where = Path(frames[-1].filename).resolve()
    roots = [
        Path(module.__file__).resolve().parent
        for name in PROJECT_PACKAGES
        if (module := sys.modules.get(name)) is not None and module.__file__
    ]
    return any(where.is_relative_to(root) for root in roots)


def _is_yaml_error(exc: BaseException) -> bool:
    yaml = sys.modules.get("yaml")
    return yaml is not None and isinstance(exc, yaml.YAMLError)


def check_output_dir(flag: str, path: Path | str) -> Path:
    """An output folder that can be made: it is a folder or does not exist yet, and no file lies in the way
    (as one of its parents). Checked before any work starts; :return: the path."""
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise ValueError(f"{flag} {str(path)!r} is a file; give a folder path")
    _check_parents(flag, path)
    return path


def check_output_file(flag: str, path: Path | str, suffixes: Sequence[str] | None = None) -> Path:
    """An output file that can be written: it is not a folder, no file lies in the way of its folder, and
    (``suffixes``) its extension is one of those allowed. Checked before any work starts; :return: the path."""
    path = Path(path)
    if suffixes is not None and path.suffix.lower() not in suffixes:
        raise ValueError(
            f"{flag} {str(path)!r}: unknown extension {path.suffix or '(none)'!r}; allowed: {', '.join(suffixes)}"
        )
    if path.is_dir():
        raise ValueError(f"{flag} {str(path)!r} is a folder; give a file path")
    _check_parents(flag, path)
    return path


def _check_parents(flag: str, path: Path) -> None:
    for parent in path.parents:  # the nearest existing parent must be a folder
        if parent.exists():
            if not parent.is_dir():
                raise ValueError(f"{flag} {str(path)!r} lies below the file {str(parent)!r}; the folder cannot be made")
            return
