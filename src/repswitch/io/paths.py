"""Where the package's files are: the repository's ``data/`` folder and the JSON sidecar of a file.

The lowest module of :mod:`repswitch.io`: it imports nothing of the package, so the readers
(:mod:`~repswitch.io.traces`, :mod:`~repswitch.io.recordings`) and the writers (:mod:`~repswitch.io.output`) can all use it.
"""
from __future__ import annotations

import os
from pathlib import Path

__all__ = ["data_dir", "sidecar_path"]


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
    here = Path(env) if env else Path(__file__).resolve().parents[3] / "data"
    if not here.is_dir():
        where = "REPSWITCH_DATA" if env else "the source checkout"
        raise ValueError(f"data directory not found at {here} ({where}); set REPSWITCH_DATA to the repository's "
                         "data/ folder or pass the files' paths explicitly")
    return here


def sidecar_path(path) -> Path:
    """The JSON sidecar of a data file (a CSV trace, a recording, an input): same name, ``.json`` suffix."""
    return Path(path).with_suffix(".json")
