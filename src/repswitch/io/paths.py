"""Where the package's files are: the repository's ``data/`` folder and the JSON sidecar of a file.

The lowest module of :mod:`repswitch.io`: it imports nothing of the package, so the readers
(:mod:`~repswitch.io.traces`, :mod:`~repswitch.io.recordings`) and the writers (:mod:`~repswitch.io.output`) can all use it.
"""
from __future__ import annotations

import os
from pathlib import Path

__all__ = ["data_dir", "checkout_data_dir", "protected_data_dirs", "sidecar_path"]


def data_dir() -> Path:
    """The folder of the recorded traces: ``$REPSWITCH_DATA`` if set, else the repository's
    ``data/`` (next to ``src/``) when the package runs from a source checkout.

    An installed package has no repository around it: set ``REPSWITCH_DATA`` or pass the
    files' paths explicitly.

    Raises
    ------
    ValueError
        The folder does not exist.
    """
    env = os.environ.get("REPSWITCH_DATA")
    here = Path(env) if env else checkout_data_dir()
    if not here.is_dir():
        where = "REPSWITCH_DATA" if env else "the source checkout"
        raise ValueError(f"data directory not found at {here} ({where}); set REPSWITCH_DATA to the repository's "
                         "data/ folder or pass the files' paths explicitly")
    return here


def checkout_data_dir() -> Path:
    """The ``data/`` folder of the source checkout the package runs from (next to ``src/``; it may not exist)."""
    return Path(__file__).resolve().parents[3] / "data"


def protected_data_dirs() -> list[Path]:
    """The folders no command may write into (:func:`repswitch.io.output.check_output_path`), resolved.

    The source checkout's ``data/`` whenever it exists, whatever ``REPSWITCH_DATA`` says, and the
    folder ``REPSWITCH_DATA`` names if it is a data folder (a directory holding a ``MANIFEST``);
    a missing folder, or one without ``MANIFEST`` (e.g. a parent folder), protects nothing more.
    """
    out = []
    checkout = checkout_data_dir()
    if checkout.is_dir():
        out.append(checkout.resolve())
    env = os.environ.get("REPSWITCH_DATA")
    if env and (Path(env) / "MANIFEST").is_file():
        here = Path(env).resolve()
        if here not in out:
            out.append(here)
    return out


def sidecar_path(path) -> Path:
    """The JSON sidecar of a data file (a CSV trace, a recording, an input): same name, ``.json`` suffix."""
    return Path(path).with_suffix(".json")
