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


class _Parser(argparse.ArgumentParser):
    """An ``ArgumentParser`` whose errors are one line (``prog: error: ...; see prog --help``), exit 2."""

    def error(self, message):
        text = " ".join(str(message).split())
        self.exit(2, f"{self.prog}: error: {text} (see `{self.prog} --help`)\n")


def build_parser() -> argparse.ArgumentParser:
    """The top-level parser with every discovered sub-command."""
    parser = _Parser(prog="repswitch", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", required=True)
    for info in sorted(pkgutil.iter_modules(__path__), key=lambda m: m.name):
        module = importlib.import_module(f"{__name__}.{info.name}")
        if hasattr(module, "register"):
            module.register(sub)
    return parser


def _one_line(exc: BaseException) -> str:
    """The message of ``exc`` on one line (``OSError`` with its file name, ``MemoryError`` explained)."""
    if isinstance(exc, MemoryError):
        text = str(exc) or "the request needs more memory than is available"
        text = f"out of memory: {text}; use a smaller problem (e.g. a smaller --N)"
    elif isinstance(exc, OSError) and exc.strerror:
        text = exc.strerror + (f": {exc.filename}" if exc.filename else "")
    else:
        text = str(exc) or type(exc).__name__
    return " ".join(text.split())


def main(argv=None) -> int:
    """Parse ``argv`` and run the command.

    Expected errors exit with status 2 and one line ``repswitch <command>: error: ...`` on
    stderr: bad input (``ValueError``, including a diverged simulation and a refused output
    path), file-system errors (``OSError``) and ``MemoryError``.  Ctrl-C
    (``KeyboardInterrupt``) exits with status 130 (128 + SIGINT) and one line; no partial
    output file is left (outputs are written atomically, :mod:`repswitch.io.output`).
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except KeyboardInterrupt:
        parser.exit(130, f"repswitch {args.command}: interrupted by the user (Ctrl-C)\n")
    except (ValueError, OSError, MemoryError) as exc:
        parser.exit(2, f"repswitch {args.command}: error: {_one_line(exc)}\n")
