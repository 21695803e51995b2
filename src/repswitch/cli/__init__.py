"""Command-line interface: ``repswitch <command> ...`` (also ``python -m repswitch``).

Each module of this package that defines ``register(subparsers)`` adds one or
more sub-commands; they are discovered at start-up, so a new command is a new
module, not an edit here.
"""
from __future__ import annotations

import argparse
import importlib
import pkgutil

__all__ = ["main", "build_parser"]


def build_parser() -> argparse.ArgumentParser:
    """The top-level parser with every discovered sub-command."""
    parser = argparse.ArgumentParser(prog="repswitch", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    for info in sorted(pkgutil.iter_modules(__path__), key=lambda m: m.name):
        module = importlib.import_module(f"{__name__}.{info.name}")
        if hasattr(module, "register"):
            module.register(sub)
    return parser


def main(argv=None) -> int:
    """Parse ``argv`` and run the command; bad input exits with status 2 and a one-line message."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except ValueError as exc:
        parser.exit(2, f"repswitch {args.command}: error: {exc}\n")
