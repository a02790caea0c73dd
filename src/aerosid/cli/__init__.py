"""Command-line interface: ``aerosid <command>``.

A thin layer over the library. Each sub-command lives in its own module of this
package and exposes ``register(subparsers)`` which adds its parser and sets
``func``; :func:`main` dispatches and turns every :class:`~aerosid.AerosidError`
into a one-line message on stderr and exit status 2 (no traceback).

A command-line process gives XLA's CPU client one thread in its pool
(``PJRT_NPROC=1`` unless the environment sets it): aerosid's kernels are
sequential scans, and the pool's other threads only spin between their small
operations (tail-sitter seven-stage case, cache filled: 11.4 -> 8.0 s CPU, wall
7.7 -> 7.8 s; airship multi-start 1.75 -> 1.55 s CPU; HFB-320 output and filter
error unchanged; the same bits).
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys

from aerosid import __version__
from aerosid.errors import AerosidError

# sub-command modules, in the order shown by --help
_COMMANDS = ("demo", "inspect", "run", "batch", "report", "smooth", "compat", "design", "modes",
             "freq", "models")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="aerosid", description="Flight-vehicle system identification from flight data."
    )
    parser.add_argument("--version", action="version", version=f"aerosid {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    for name in _COMMANDS:
        importlib.import_module(f"aerosid.cli.{name}").register(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``aerosid`` console script; returns the exit status."""
    os.environ.setdefault("PJRT_NPROC", "1")  # before JAX is imported (module notes)
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except AerosidError as exc:
        print(f"aerosid {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"aerosid {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # output piped into e.g. `head`: stop quietly
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
