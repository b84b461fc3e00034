"""``sb3-span-check FILE.json`` (also ``sb3-span-check check FILE.json`` and ``python -m sb3_span.envs.stability
check FILE.json``): one JSON verdict line per structure."""

from __future__ import annotations

import argparse
import json
import sys

from sb3_span.envs.cli_errors import error_boundary
from sb3_span.envs.polygons import check_structure


@error_boundary("sb3-span-check")
def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if argv and argv[0] not in ("check", "-h", "--help"):
        argv = ["check", *argv]  # the documented short form: sb3-span-check FILE.json
    parser = argparse.ArgumentParser(
        prog="sb3-span-check", description="Check the static stability of block structures given as JSON."
    )
    sub = parser.add_subparsers(dest="command", required=True)
    chk = sub.add_parser("check", help='print one JSON line per structure: {"stable": true|false, ...}')
    chk.add_argument("file", help="JSON file with one structure object or a list of them ('-' for stdin)")
    chk.add_argument("--margin", action="store_true", help="also report the horizontal load-factor margin")
    args = parser.parse_args(argv)
    try:
        text = sys.stdin.read() if args.file == "-" else open(args.file, encoding="utf-8").read()
    except IsADirectoryError:
        print(f"sb3-span-check: error: {args.file!r} is a directory; give a JSON file", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"sb3-span-check: error: cannot read {args.file!r}: {exc.strerror}", file=sys.stderr)
        return 2
    except UnicodeDecodeError as exc:
        print(f"sb3-span-check: error: {args.file!r} is not UTF-8 text ({exc.reason} at byte {exc.start})", file=sys.stderr)
        return 2
    try:
        data = json.loads(text)
    except json.JSONDecodeError as exc:
        print(f"sb3-span-check: error: {args.file!r} is not valid JSON: {exc}", file=sys.stderr)
        return 2
    except RecursionError:
        print(f"sb3-span-check: error: {args.file!r} nests JSON too deeply to be a structure", file=sys.stderr)
        return 2
    structures = data if isinstance(data, list) else [data]
    if not structures:
        print(
            f"sb3-span-check: error: {args.file!r} holds an empty list; give one structure object or a list of them",
            file=sys.stderr,
        )
        return 2
    try:
        results = [check_structure(s, margin=args.margin) for s in structures]
    except ValueError as exc:
        print(f"sb3-span-check: error: {args.file!r}: {exc}", file=sys.stderr)
        return 2
    for r in results:
        print(json.dumps(r))
    return 0 if all(r["stable"] is not None for r in results) else 3
