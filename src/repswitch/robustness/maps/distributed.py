"""The Fig. 8 map as independent tasks: in this process, or on a Dask cluster, cached per task (§III-B, Fig. 8).

The map of paper Fig. 8 (the largest interval certified by the quadratic test (16) for every
gain ``C``) at ``N = 125``, for both realisations of the gain error (``gain_at`` input and
output), is hundreds of Lyapunov tests.  The search of one gain (:mod:`repswitch.robustness.maps.search`) follows the
path nominal, diagonal, lower, upper, and each leg starts where the previous one stopped, with
its margin; the gains and the realisations are independent.  So the unit of work is one *leg*
of one gain and one realisation: a chain of three tasks per gain, the chains independent of
each other.

A task takes over from the previous leg everything the serial search of
:func:`~repswitch.robustness.maps.region.gain_map` carries from one leg to the next: the necessary bounds (computed once,
in the first task), the extents reached, the margin of the last certified interval and the
test's continuation (:meth:`~repswitch.robustness.quadratic.kyp.MultiplierTest.state`: the ``eta`` of the last certificate
of its fall-back Riccati search, and whether the multiplier programmes have been solved before,
which decides how cvxpy hands them to Clarabel).  Each task therefore runs exactly the tests the
serial search runs, in the same state, and the rows are identical to :func:`~repswitch.robustness.maps.region.gain_map`'s, except ``seconds``: here the
sum of the times of the gain's tasks (each builds its own test, and the loop where the task's design
has not built it yet: on a cluster every task), there the wall time of the gain.  A backend that cannot hand its state over (the first-order test's warm start, cvxpy)
runs its whole search as one task.

A map's tasks are :class:`MapTask` (a design, a realisation, :class:`~repswitch.robustness.maps.region.MapSettings`):
the design of gain ``C`` is ``dataclasses.replace(design, C=C)`` of the map's design, any model,
``N`` and ``Q`` the simulator accepts.  The dwell-time bounds of :mod:`repswitch.robustness.maps.dwell` over a
grid of gains and periods ``N`` (:func:`run_dwell_grid`) are tasks of the same kind,
:class:`DwellTask`, one per gain and ``N`` and independent of each other (a row of :func:`~repswitch.robustness.maps.dwell.dwell_gain_row`), through the same cache; with a time
``budget`` a row depends on the machine's speed, without one it does not.  Any task whose row is
independent of the others runs the same way (:func:`run_row_task`, :func:`run_row_tasks`): the
rows of the two-axis rotation map, :class:`~repswitch.jacobian.maps.RotationTask`.

The cache holds one small JSON file per task, named by the SHA-256 of everything that determines
its result: the task (its design's model, ``N``, ``Q`` and ``C`` as a digest, ``gain_at`` and the
settings), the legs, the state it starts from, the source of every module of the package
(:func:`source_digest`) and the versions of the numerical packages (:data:`PACKAGES`).  Files are written
atomically (:func:`~repswitch.io.output.atomic_open`), so an interrupted map resumes from its last
finished tasks; a file that does not parse, or whose key or checksum does not match its content,
is recomputed and rewritten, never trusted.  On a cluster the cache folder must be shared by the
workers.
"""
from __future__ import annotations

import contextlib
import hashlib
import importlib.metadata
import importlib.util
import json
import pickle
import sys
import time
import uuid
from dataclasses import asdict, dataclass, replace
from pathlib import Path

from ... import __version__
from ...io.output import atomic_open
from ..._validate import check_int
from .dwell import DwellSettings, dwell_gain_row
from .region import MapSettings, default_backend, make_test, search_limits
from .search import LEGS, Recorder, SearchResult, walk_leg

__all__ = ["PACKAGES", "WORKER_ENV", "INSTALL_HINT", "MapTask", "DwellTask", "MapRun", "source_digest",
           "code_version", "design_digest", "task_key", "run_task", "run_map", "gain_map", "run_row_task",
           "run_row_tasks", "run_dwell_grid", "connect", "dask_distributed"]

#: Packages whose versions determine a task's result, with the package's source.
PACKAGES = ("numpy", "scipy", "cvxpy", "clarabel", "scs", "control")

#: Backends whose test hands its state from one leg to the next (:meth:`~repswitch.robustness.quadratic.kyp.MultiplierTest.state`):
#: their searches are split into one task per leg.
SPLIT_BACKENDS = ("kyp",)

#: Environment of the worker processes of :func:`connect` (small dense matrices: BLAS threads only contend).
WORKER_ENV = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}

#: How to get Dask, for the message when it is missing.
INSTALL_HINT = "pip install 'repswitch[parallel]' (or pip install 'dask[distributed]')"

#: Version of the cache files' layout.
CACHE_FORMAT = 1


def source_digest(root) -> str:
    """SHA-256 of every module under the folder ``root`` (a package's source): each ``.py`` file's
    path relative to ``root`` and its bytes, in sorted order of the paths."""
    root = Path(root)
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*.py"), key=lambda p: p.relative_to(root).as_posix()):
        digest.update(path.relative_to(root).as_posix().encode() + b"\0" + path.read_bytes() + b"\0")
    return digest.hexdigest()


def code_version() -> dict:
    """Version of the code that computes a task: repswitch's version, the :func:`source_digest` of the
    installed package (every module, read at each call: about 20 ms) and the versions of
    :data:`PACKAGES` (computed where the task runs)."""
    package = Path(importlib.util.find_spec("repswitch").origin).parent
    return {"repswitch": __version__, "source_sha256": source_digest(package),
            **{p: importlib.metadata.version(p) for p in PACKAGES}}


def _canonical(obj) -> str:
    """Deterministic JSON (sorted keys; floats round-trip exactly, infinities as ``Infinity``)."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"))


def design_digest(design) -> str:
    """SHA-256 of what a design's loop is built from (:func:`repswitch.closedloop.mode_matrices`): its
    model, ``N``, ``Q``, feedback controller ``C`` and what its law's closed switch acts on (the
    ``gate``, which changes the loop's realisation), pickled."""
    return hashlib.sha256(pickle.dumps((design.model, design.N, design.q, design.C, design.law.gate),
                                       protocol=4)).hexdigest()


@dataclass(frozen=True)
class MapTask:
    """The search of one gain of a map in one realisation: the design of that gain
    (``dataclasses.replace(design, C=C)``), ``gain_at`` and the search's settings (``backend`` resolved)."""

    design: object
    gain_at: str
    settings: MapSettings

    def describe(self) -> dict:
        """Everything that determines the task's result, as JSON (the design as :func:`design_digest`)."""
        s = self.settings
        return {"design": design_digest(self.design), "N": self.design.N, "C": float(self.design.C),
                "gain_at": self.gain_at, "kind": s.kind, "backend": s.backend, "margin": float(s.margin),
                "method": s.method, "step": float(s.step), "tol": float(s.tol),
                "options": dict(sorted(s.options.items()))}


@dataclass(frozen=True)
class DwellTask:
    """One row of a dwell grid: the design of that gain and period and the row's settings (a row task,
    :func:`run_row_task`)."""

    design: object
    settings: DwellSettings

    #: The task's label in its cache key.
    legs = ("dwell",)

    def describe(self) -> dict:
        """Everything that determines the row, as JSON (the design as :func:`design_digest`)."""
        return {"design": design_digest(self.design), "N": self.design.N, "C": float(self.design.C),
                "kind": "dwell", "backend": "barrier", "method": "pieces", **asdict(self.settings)}

    def row(self) -> dict:
        """The row (:func:`~repswitch.robustness.maps.dwell.dwell_gain_row`)."""
        return dwell_gain_row(self.design, self.settings)


def _inputs(state) -> dict | None:
    """The part of a chain's state that determines the next task (not its history or times)."""
    if state is None:
        return None
    return {k: state[k] for k in ("limits", "s", "a", "last_certified", "test_state")}


def task_key(task, legs, state) -> str:
    """SHA-256 naming the cache file of the task (:class:`MapTask`, :class:`DwellTask`) that runs
    ``legs`` from ``state``."""
    return hashlib.sha256(_canonical({"format": CACHE_FORMAT, "job": task.describe(), "legs": list(legs),
                                      "state": _inputs(state), "code": code_version()}).encode()).hexdigest()


def _load(cache, key: str):
    """``(state, status)``: the cached result and ``"hit"``, or ``None`` and ``"miss"`` / ``"corrupt"``; a
    ``ValueError`` naming the entry if it is a directory."""
    if cache is None:
        return None, "miss"
    path = Path(cache) / f"{key}.json"
    if path.is_dir():   # refused before the task runs: its result could not be written there
        raise ValueError(f"cache entry {path} is a directory, not a file; remove it (the task's result is written "
                         "there)")
    if not path.exists():
        return None, "miss"
    try:
        record = json.loads(path.read_text(encoding="utf-8"))
        result = record["result"]
        ok = (record["format"] == CACHE_FORMAT and record["key"] == key
              and record["sha256"] == hashlib.sha256(_canonical(result).encode()).hexdigest())
    except (OSError, UnicodeDecodeError, ValueError, KeyError, TypeError):
        return None, "corrupt"
    return (result, "hit") if ok else (None, "corrupt")


def _store(cache, key: str, task, legs, result: dict) -> None:
    """Write one task's result atomically (a readable summary of the task beside it)."""
    if cache is None:
        return
    described = task.describe()
    summary = {k: described.get(k) for k in ("N", "C", "gain_at", "kind", "backend", "method")}
    record = {"format": CACHE_FORMAT, "key": key, "job": summary, "legs": list(legs), "result": result,
              "sha256": hashlib.sha256(_canonical(result).encode()).hexdigest()}
    with atomic_open(Path(cache) / f"{key}.json", "w", encoding="utf-8") as fh:
        fh.write(_canonical(record))


def _first_state(modes) -> dict:
    """The state before the first leg: the necessary bounds, or the stop of an unstable nominal loop."""
    state = {"limits": None, "s": 0.0, "a": 0.0, "b": 0.0, "last_certified": None, "test_state": None,
             "history": [], "stop": None, "note": None, "seconds": 0.0}
    try:
        state["limits"] = [float(v) for v in search_limits(modes)]
    except ValueError as exc:  # nominal loop unstable: nothing to certify (as region.gain_map)
        state.update(stop="unstable", note=str(exc))
    return state


def _walk(task: MapTask, legs, state):
    """Run ``legs`` from ``state`` (``None``: the start, with the nominal test); the new state."""
    s = task.settings
    modes = task.design.polytope(task.gain_at)
    if state is None:
        state = _first_state(modes)
        if state["stop"] is not None:
            return state
    state = {k: v for k, v in state.items() if k not in ("task", "task_seconds")}
    state["history"] = list(state["history"])
    test = make_test(modes, s.kind, s.backend, s.margin, **s.options)
    if state["test_state"] is not None:
        test.restore(state["test_state"])
    check = Recorder(test, None)
    check.last_certified = state["last_certified"]
    if legs[0] == "diagonal" and not check(0.0, 0.0, "nominal")[0]:
        state["stop"] = "nominal"
    else:
        for leg in legs:
            h = walk_leg(check, s.method, leg, state["limits"], state["s"], state["a"], s.step, s.tol)
            if leg == "diagonal":
                state["s"] = h
            else:
                state["a" if leg == "lower" else "b"] = state["s"] + h
    state["history"] += check.history
    state["last_certified"] = check.last_certified
    state["test_state"] = test.state() if hasattr(test, "state") else None
    return state


def run_task(task: MapTask, legs, state, cache=None) -> dict:
    """One task: ``legs`` of ``task``'s search from ``state`` (the previous task's result), through the cache.

    Returns the new state of the chain with ``task`` (this task's ``legs``, ``status`` ``"hit"``,
    ``"miss"``, ``"corrupt"`` or ``"skipped"``, ``computed`` and ``seconds``) for the report.
    """
    legs = list(legs)
    if state is not None and state["stop"] is not None:  # nothing left to search on this gain
        return dict(state, task={"legs": legs, "status": "skipped", "computed": False, "seconds": 0.0})
    key = None if cache is None else task_key(task, legs, state)       # the source is read for a cache only
    result, status = _load(cache, key)
    if result is None:
        start = time.perf_counter()
        result = _walk(task, legs, state)
        seconds = time.perf_counter() - start
        result["seconds"] = (0.0 if state is None else state["seconds"]) + seconds
        result["task_seconds"] = seconds
        _store(cache, key, task, legs, result)
    return dict(result, task={"legs": legs, "status": status, "computed": status != "hit",
                              "seconds": result["task_seconds"]})


def _row(task: MapTask, state: dict) -> dict:
    """The row of :func:`~repswitch.robustness.maps.region.gain_map` from a chain's final state."""
    C, seconds = task.design.C, state["seconds"]
    if state["stop"] == "unstable":
        return {"C": C, "delta_min": 0.0, "delta_max": 0.0, "solves": 0, "seconds": seconds, "spectral_min": 0.0,
                "spectral_max": 0.0, "certified_nominal": False, "note": state["note"]}
    solves = len(state["history"])
    if state["stop"] == "nominal":
        res = SearchResult(0.0, 0.0, solves, seconds, task.settings.method, False)
    else:
        res = SearchResult(-state["a"], state["b"], solves, seconds, task.settings.method, True)
    row = res.summary()
    row.update({"C": C, "seconds": seconds, "spectral_min": state["limits"][0], "spectral_max": state["limits"][1]})
    return row


def _chain(task: MapTask) -> list:
    """The legs of one search's tasks: one per leg where the test hands its state over, else one."""
    return [[leg] for leg in LEGS] if task.settings.backend in SPLIT_BACKENDS else [list(LEGS)]


@dataclass
class MapRun:
    """Rows of a map run and a report of its tasks.

    Attributes
    ----------
    rows : dict
        ``{gain_at: rows of region.gain_map}`` (:func:`run_map`) or ``{N: rows of
        dwell.dwell_map}`` (:func:`run_dwell_grid`).
    tasks : list of dict
        One per task: ``gain_at`` (or ``N``), ``C``, ``legs``, ``status``, ``computed``, ``seconds``
        (its own compute time, as recorded when it was computed), ``chain`` (index of its gain's
        chain; a dwell row is a chain of one task).
    seconds : float
        Wall time of the run.
    """

    rows: dict
    tasks: list
    seconds: float

    @property
    def computed(self) -> int:
        """Tasks computed in this run (not taken from the cache)."""
        return sum(t["computed"] for t in self.tasks)

    def expected_wall(self, workers: int) -> float:
        """Wall time of the same tasks on ``workers`` workers, from their measured costs: the sum of
        the task times over ``workers``, bounded below by the longest chain (its legs are sequential)."""
        chains = {}
        for t in self.tasks:
            chains[t["chain"]] = chains.get(t["chain"], 0.0) + t["seconds"]
        return max(sum(chains.values()) / workers, max(chains.values(), default=0.0))


class _NoBar:
    """Stands for the progress bar when it is off or tqdm is not installed."""

    def update(self, n: int = 1) -> None:
        """Nothing to show."""

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False


def _progress_bar(total: int, progress: bool):
    """A tqdm bar of ``total`` tasks on standard error (none without tqdm or if ``progress`` is false)."""
    try:
        from tqdm import tqdm
    except ImportError:
        return _NoBar()
    return tqdm(total=total, desc="lmi-map", unit="task", file=sys.stderr) if progress else _NoBar()


def _serial(tasks, cache, bar):
    """Every chain in this process, in order: ``[[task results of chain 0], ...]``."""
    out = []
    for task in tasks:
        results, state = [], None
        for legs in _chain(task):
            state = run_task(task, legs, state, cache)
            results.append(state)
            bar.update()
        out.append(results)
    return out


def _on_client(client, tasks, cache, bar):
    """Every chain on the Dask ``client``: each task a future that waits for its chain's previous one."""
    from distributed import as_completed

    chains = []
    for i, task in enumerate(tasks):
        futures, prev = [], None
        for legs in _chain(task):
            key = f"lmi-map-{task.gain_at}-C{task.design.C:g}-{'+'.join(legs)}-{uuid.uuid4().hex[:8]}"
            prev = client.submit(run_task, task, legs, prev, cache, key=key, pure=False, priority=-i)
            futures.append(prev)
        chains.append(futures)
    for _ in as_completed([f for fs in chains for f in fs]):
        bar.update()
    return [[f.result() for f in fs] for fs in chains]


def run_map(design, gains, gain_ats=("input",), settings: MapSettings = MapSettings(), client=None, cache=None,
            progress: bool = True) -> MapRun:
    """The Fig. 8 map for every gain and every realisation in ``gain_ats``, as tasks (module docstring).

    Parameters
    ----------
    design, gains, settings
        As :func:`~repswitch.robustness.maps.region.gain_map`: gain ``C`` is searched on
        ``dataclasses.replace(design, C=C)``.
    gain_ats : sequence of {"input", "output"}
        Realisations of the gain error; their chains run side by side.
    client : distributed.Client, optional
        Run the tasks on this Dask client (:func:`connect`); ``None``: in this process, in order
        (Dask is not imported).
    cache : str or Path, optional
        Folder of the task cache (created if missing; shared by the workers on a cluster).
    progress : bool
        Progress bar (tqdm) on standard error.
    """
    gains = [float(C) for C in gains]
    if not gains:
        raise ValueError("gains must contain at least one gain")
    if settings.backend is None:
        settings = replace(settings, backend=default_backend(settings.kind))
    if settings.method == "screened" and settings.backend != "kyp":
        raise ValueError(f"method 'screened' needs the kyp backend (its multiplier programme is the screen), "
                         f"got backend {settings.backend!r}")
    tasks = [MapTask(replace(design, C=C), g, settings) for g in gain_ats for C in gains]
    if cache is not None:
        Path(cache).mkdir(exist_ok=True)
    start = time.perf_counter()
    with _progress_bar(sum(len(_chain(t)) for t in tasks), progress) as bar:
        chains = _serial(tasks, cache, bar) if client is None else _on_client(client, tasks, cache, bar)
    rows = {g: [] for g in gain_ats}
    report = []
    for i, (task, results) in enumerate(zip(tasks, chains)):
        rows[task.gain_at].append(_row(task, results[-1]))
        report += [dict(r["task"], gain_at=task.gain_at, C=task.design.C, chain=i) for r in results]
    return MapRun(rows, report, time.perf_counter() - start)


def gain_map(design, gains, settings: MapSettings = MapSettings(), gain_at: str = "input", client=None, cache=None,
             progress: bool = True) -> list[dict]:
    """:func:`~repswitch.robustness.maps.region.gain_map` (same arguments, same rows) run as tasks by :func:`run_map`."""
    return run_map(design, gains, (gain_at,), settings, client=client, cache=cache, progress=progress).rows[gain_at]


def run_row_task(task, cache=None) -> dict:
    """One row task, through the cache: ``{"row", "task_seconds", "task"}`` with ``task`` as in :func:`run_task`.

    A row task is independent of every other: an object with ``describe()`` (everything that
    determines its row, as JSON: the cache key with ``legs``, a tuple of labels) and ``row()`` (the
    row, a JSON-friendly dict), e.g. :class:`DwellTask` or
    :class:`~repswitch.jacobian.maps.RotationTask`.
    """
    key = None if cache is None else task_key(task, list(task.legs), None)
    result, status = _load(cache, key)
    if result is None:
        start = time.perf_counter()
        row = task.row()
        result = {"row": row, "task_seconds": time.perf_counter() - start}
        _store(cache, key, task, list(task.legs), result)
    return dict(result, task={"legs": list(task.legs), "status": status, "computed": status != "hit",
                              "seconds": result["task_seconds"]})


def run_row_tasks(tasks, client=None, cache=None, progress: bool = True) -> list[dict]:
    """Every row task of ``tasks`` (:func:`run_row_task`) in this process, in order, or on the Dask
    ``client`` (the earlier tasks first); their results in the order of ``tasks``.  ``cache`` and
    ``progress`` as :func:`run_map`."""
    tasks = list(tasks)
    if cache is not None:
        Path(cache).mkdir(exist_ok=True)
    with _progress_bar(len(tasks), progress) as bar:
        if client is None:
            results = []
            for task in tasks:
                results.append(run_row_task(task, cache))
                bar.update()
            return results
        from distributed import as_completed

        futures = [client.submit(run_row_task, task, cache, pure=False, priority=-i,
                                 key=f"{'+'.join(task.legs)}-{i}-{uuid.uuid4().hex[:8]}")
                   for i, task in enumerate(tasks)]
        for _ in as_completed(futures):
            bar.update()
        return [f.result() for f in futures]


def run_dwell_grid(design, Ns, gains, settings: DwellSettings = DwellSettings(), client=None, cache=None,
                   progress: bool = True) -> MapRun:
    """The dwell-time rows of :func:`~repswitch.robustness.maps.dwell.dwell_map` for every period in ``Ns`` and gain in
    ``gains``, as independent tasks (module docstring); ``rows`` is ``{N: rows of dwell_map}``.

    Parameters
    ----------
    design : ControllerDesign
        The base design: the row of period ``N`` and gain ``C`` is that of
        ``dataclasses.replace(design, N=N, C=C)``.
    Ns : sequence of int
        Periods of the PRC; the dwell of each is ``settings.dwell`` if given, else ``N`` (the default law).
    gains, settings
        As :func:`~repswitch.robustness.maps.dwell.dwell_map`.
    client, cache, progress
        As :func:`run_map`.  The tasks of the largest ``N`` (the dearest) are submitted first.
    """
    Ns = [check_int(N, "N", minimum=1) for N in Ns]
    gains = [float(C) for C in gains]
    if not Ns or not gains:
        raise ValueError("Ns and gains must each contain at least one value")
    tasks = [DwellTask(replace(design, N=N, C=C), settings) for N in sorted(Ns, reverse=True) for C in gains]
    start = time.perf_counter()
    results = run_row_tasks(tasks, client, cache, progress)
    rows = {N: [] for N in Ns}
    report = []
    for i, (task, result) in enumerate(zip(tasks, results)):
        rows[task.design.N].append(result["row"])
        report.append(dict(result["task"], N=task.design.N, C=task.design.C, chain=i))
    return MapRun(rows, report, time.perf_counter() - start)


def dask_distributed():
    """The ``distributed`` package, or an ``ImportError`` that says how to install it."""
    try:
        import distributed
    except ImportError:
        raise ImportError(f"Dask is not installed; {INSTALL_HINT}") from None
    return distributed


@contextlib.contextmanager
def connect(workers: int = 2, scheduler: str | None = None):
    """A Dask client: to the scheduler at ``scheduler`` (e.g. ``tcp://10.0.0.1:8786``), else to a
    ``LocalCluster`` of ``workers`` processes of one thread each, with :data:`WORKER_ENV`."""
    distributed = dask_distributed()
    if scheduler is not None:
        with distributed.Client(scheduler) as client:
            yield client
        return
    with distributed.LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, env=WORKER_ENV,
                                  dashboard_address=None) as cluster, distributed.Client(cluster) as client:
        yield client
