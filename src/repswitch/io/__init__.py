"""Reading and writing: recorded traces, real breathing recordings, the outputs of a run.

* :mod:`.traces` — the recorded traces of ``data/`` (CSV + JSON sidecar, MANIFEST checksums);
* :mod:`.recordings` — the ExtMarker breathing recordings (loader, resampling, pixel scaling);
* :mod:`.designfile` — a design file: the plant, ``N``, ``Q``, ``C``, ``Cref`` and the law as TOML;
* :mod:`.output` — where a run may write and how (checked paths, atomic writes, CSV, JSON);
* :mod:`.paths` — where the files are (the repository's ``data/``, a file's JSON sidecar).
"""
