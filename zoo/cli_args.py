"""Small helpers to read and default rl-zoo style command-line flags without re-declaring them."""

from __future__ import annotations


def flag_value(argv: list[str], *names: str) -> str | None:
    """Value of the first of ``names`` found in ``argv`` (``--flag value`` or ``--flag=value``)."""
    for i, arg in enumerate(argv):
        for name in names:
            if arg == name:
                if i + 1 >= len(argv):
                    raise ValueError(f"flag {name} needs a value")
                return argv[i + 1]
            if arg.startswith(name + "="):
                return arg.split("=", 1)[1]
    return None


def with_default(argv: list[str], value: str, *names: str) -> list[str]:
    """``argv`` with ``names[0] value`` appended unless one of ``names`` is already there."""
    return argv if flag_value(argv, *names) is not None else [*argv, names[0], value]


def pop_flag(argv: list[str], name: str) -> tuple[list[str], str | None]:
    """Remove ``name value`` from ``argv``; returns the rest and the value (None if absent)."""
    value = flag_value(argv, name)
    if value is None:
        return argv, None
    out, skip = [], False
    for arg in argv:
        if skip:
            skip = False
            continue
        if arg == name:
            skip = True
            continue
        if arg.startswith(name + "="):
            continue
        out.append(arg)
    return out, value
