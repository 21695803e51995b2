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
sum of the times of the gain's tasks (each builds its own loop and test), there the wall time of
the gain.  A backend that cannot hand its state over (the first-order test's warm start, cvxpy)
runs its whole search as one task.

The dwell-time bounds of :mod:`repswitch.robustness.maps.dwell` over a grid of gains and periods ``N``
(:func:`run_dwell_grid`) are tasks of the same kind, one per gain and ``N`` and independent of
each other (a row of :func:`~repswitch.robustness.maps.dwell.dwell_gain_row`), through the same cache; with a time
``budget`` a row depends on the machine's speed, without one it does not.

The cache holds one small JSON file per task, named by the SHA-256 of everything that determines
its result: the job (``N``, ``C``, ``gain_at``, ``q``, kind, backend, margin, method, step, tol,
options), the legs, the state it starts from, the source of the modules that compute it
(:data:`CODE`) and the versions of the numerical packages (:data:`PACKAGES`).  Files are written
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
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

from ... import __version__
from ...io.output import atomic_open
from ..._validate import check_choice, check_int
from ..certificate import DEFAULT_MARGIN
from ..dwell.lyapunov import DWELL_MARGIN
from .dwell import check_path, check_start, dwell_gain_row
from ..polytope import loop_polytope
from .region import default_backend, make_test, search_limits
from .search import LEGS, METHODS, Recorder, SearchResult, walk_leg

__all__ = ["CODE", "PACKAGES", "WORKER_ENV", "INSTALL_HINT", "MapRun", "code_version", "task_key", "run_task",
           "run_map", "gain_map", "run_dwell_task", "run_dwell_grid", "connect", "dask_distributed"]

#: Modules whose source determines a task's result: their digest is part of every cache key.
CODE = ("repswitch.robustness.maps.distributed", "repswitch.robustness.maps.search", "repswitch.robustness.maps.region",
        "repswitch.robustness.quadratic.kyp", "repswitch.robustness.quadratic.lmi", "repswitch.robustness.quadratic.firstorder",
        "repswitch.robustness.certificate", "repswitch.robustness.conditions", "repswitch.robustness.polytope",
        "repswitch.robustness.bounds.spectral", "repswitch.closedloop", "repswitch.prc", "repswitch.difference",
        "repswitch.filters", "repswitch.plants", "repswitch._validate", "repswitch.robustness.dwell.lyapunov",
        "repswitch.robustness.maps.dwell", "repswitch.robustness.dwell.barrier", "repswitch.robustness.bounds.falsify",
        "repswitch.robustness.dwell.interior", "repswitch.robustness.refute.certificate",
        "repswitch.robustness.dwell.continuation", "repswitch.robustness.dwell.lazy", "repswitch.robustness.dwell.path",
        "repswitch.robustness.dwell.graphs", "repswitch.robustness.linalg")

#: Packages whose versions determine it.
PACKAGES = ("numpy", "scipy", "cvxpy", "clarabel", "control")

#: Backends whose test hands its state from one leg to the next (:meth:`~repswitch.robustness.quadratic.kyp.MultiplierTest.state`):
#: their searches are split into one task per leg.
SPLIT_BACKENDS = ("kyp",)

#: Environment of the worker processes of :func:`connect` (small dense matrices: BLAS threads only contend).
WORKER_ENV = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}

#: How to get Dask, for the message when it is missing.
INSTALL_HINT = "pip install 'repswitch[parallel]' (or pip install 'dask[distributed]')"

#: Version of the cache files' layout.
CACHE_FORMAT = 1


@lru_cache(maxsize=1)
def code_version() -> dict:
    """Version of the code that computes a task: repswitch's version, the SHA-256 of the sources of
    :data:`CODE` and the versions of :data:`PACKAGES` (computed where the task runs)."""
    digest = hashlib.sha256()
    for name in CODE:
        digest.update(name.encode() + b"\0" + Path(importlib.util.find_spec(name).origin).read_bytes())
    return {"repswitch": __version__, "source_sha256": digest.hexdigest(),
            **{p: importlib.metadata.version(p) for p in PACKAGES}}


def _canonical(obj) -> str:
    """Deterministic JSON (sorted keys; floats round-trip exactly, infinities as ``Infinity``)."""
    return json.dumps(obj, sort_keys=True, separators=(",", ":"))


def _q_digest(q) -> str | None:
    """``None`` for the paper's ``Q`` (the default), else the SHA-256 of the pickled filter."""
    return None if q is None else hashlib.sha256(pickle.dumps(q, protocol=4)).hexdigest()


def _job(N, C, gain_at, q, kind, backend, margin, method, step, tol, options) -> dict:
    """Everything that determines the search of one gain and one realisation."""
    return {"N": int(N), "C": float(C), "gain_at": gain_at, "q": q, "kind": kind, "backend": backend,
            "margin": float(margin), "method": method, "step": float(step), "tol": float(tol),
            "options": dict(sorted(options.items()))}


def _inputs(state) -> dict | None:
    """The part of a chain's state that determines the next task (not its history or times)."""
    if state is None:
        return None
    return {k: state[k] for k in ("limits", "s", "a", "last_certified", "test_state")}


def task_key(job: dict, legs, state) -> str:
    """SHA-256 naming the cache file of the task that runs ``legs`` of ``job`` from ``state``."""
    described = {k: v for k, v in job.items() if k != "q"}
    described["q"] = _q_digest(job["q"])
    return hashlib.sha256(_canonical({"format": CACHE_FORMAT, "job": described, "legs": list(legs),
                                      "state": _inputs(state), "code": code_version()}).encode()).hexdigest()


def _load(cache, key: str):
    """``(state, status)``: the cached result and ``"hit"``, or ``None`` and ``"miss"`` / ``"corrupt"``."""
    if cache is None:
        return None, "miss"
    path = Path(cache) / f"{key}.json"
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


def _store(cache, key: str, job: dict, legs, result: dict) -> None:
    """Write one task's result atomically (a readable summary of the job beside it)."""
    if cache is None:
        return
    summary = {k: job[k] for k in ("N", "C", "gain_at", "kind", "backend", "method")}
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


def _walk(job: dict, legs, state):
    """Run ``legs`` from ``state`` (``None``: the start, with the nominal test); the new state."""
    modes = loop_polytope(job["N"], job["C"], q=job["q"], gain_at=job["gain_at"])
    if state is None:
        state = _first_state(modes)
        if state["stop"] is not None:
            return state
    state = {k: v for k, v in state.items() if k not in ("task", "task_seconds")}
    state["history"] = list(state["history"])
    test = make_test(modes, job["kind"], job["backend"], job["margin"], **job["options"])
    if state["test_state"] is not None:
        test.restore(state["test_state"])
    check = Recorder(test, None)
    check.last_certified = state["last_certified"]
    if legs[0] == "diagonal" and not check(0.0, 0.0, "nominal")[0]:
        state["stop"] = "nominal"
    else:
        for leg in legs:
            h = walk_leg(check, job["method"], leg, state["limits"], state["s"], state["a"], job["step"], job["tol"])
            if leg == "diagonal":
                state["s"] = h
            else:
                state["a" if leg == "lower" else "b"] = state["s"] + h
    state["history"] += check.history
    state["last_certified"] = check.last_certified
    state["test_state"] = test.state() if hasattr(test, "state") else None
    return state


def run_task(job: dict, legs, state, cache=None) -> dict:
    """One task: ``legs`` of ``job``'s search from ``state`` (the previous task's result), through the cache.

    Returns the new state of the chain with ``task`` (this task's ``legs``, ``status`` ``"hit"``,
    ``"miss"``, ``"corrupt"`` or ``"skipped"``, ``computed`` and ``seconds``) for the report.
    """
    legs = list(legs)
    if state is not None and state["stop"] is not None:  # nothing left to search on this gain
        return dict(state, task={"legs": legs, "status": "skipped", "computed": False, "seconds": 0.0})
    key = task_key(job, legs, state)
    result, status = _load(cache, key)
    if result is None:
        start = time.perf_counter()
        result = _walk(job, legs, state)
        seconds = time.perf_counter() - start
        result["seconds"] = (0.0 if state is None else state["seconds"]) + seconds
        result["task_seconds"] = seconds
        _store(cache, key, job, legs, result)
    return dict(result, task={"legs": legs, "status": status, "computed": status != "hit",
                              "seconds": result["task_seconds"]})


def _row(job: dict, state: dict) -> dict:
    """The row of :func:`~repswitch.robustness.maps.region.gain_map` from a chain's final state."""
    C, seconds = job["C"], state["seconds"]
    if state["stop"] == "unstable":
        return {"C": C, "delta_min": 0.0, "delta_max": 0.0, "solves": 0, "seconds": seconds, "spectral_min": 0.0,
                "spectral_max": 0.0, "certified_nominal": False, "note": state["note"]}
    solves = len(state["history"])
    if state["stop"] == "nominal":
        res = SearchResult(0.0, 0.0, solves, seconds, job["method"], False)
    else:
        res = SearchResult(-state["a"], state["b"], solves, seconds, job["method"], True)
    row = res.summary()
    row.update({"C": C, "seconds": seconds, "spectral_min": state["limits"][0], "spectral_max": state["limits"][1]})
    return row


def _chain(job: dict) -> list:
    """The tasks of one job: one per leg where the test hands its state over, else one."""
    return [[leg] for leg in LEGS] if job["backend"] in SPLIT_BACKENDS else [list(LEGS)]


@dataclass
class MapRun:
    """Rows of a map run and a report of its tasks.

    Attributes
    ----------
    rows : dict
        ``{gain_at: rows of region.gain_map}`` (:func:`run_map`) or ``{N: rows of
        dwellmap.dwell_map}`` (:func:`run_dwell_grid`).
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


def _serial(jobs, cache, bar):
    """Every chain in this process, in order: ``[[task results of chain 0], ...]``."""
    out = []
    for job in jobs:
        results, state = [], None
        for legs in _chain(job):
            state = run_task(job, legs, state, cache)
            results.append(state)
            bar.update()
        out.append(results)
    return out


def _on_client(client, jobs, cache, bar):
    """Every chain on the Dask ``client``: each task a future that waits for its chain's previous one."""
    from distributed import as_completed

    chains = []
    for i, job in enumerate(jobs):
        futures, prev = [], None
        for legs in _chain(job):
            key = f"lmi-map-{job['gain_at']}-C{job['C']:g}-{'+'.join(legs)}-{uuid.uuid4().hex[:8]}"
            prev = client.submit(run_task, job, legs, prev, cache, key=key, pure=False, priority=-i)
            futures.append(prev)
        chains.append(futures)
    for _ in as_completed([f for fs in chains for f in fs]):
        bar.update()
    return [[f.result() for f in fs] for fs in chains]


def run_map(N: int, gains, gain_ats=("input",), method: str = "bisection", kind: str = "quadratic", q=None,
            backend: str | None = None, margin: float = DEFAULT_MARGIN, step: float = 0.025, tol: float = 0.001,
            client=None, cache=None, progress: bool = True, **options) -> MapRun:
    """The Fig. 8 map for every gain and every realisation in ``gain_ats``, as tasks (module docstring).

    Parameters
    ----------
    N, gains, method, kind, q, backend, margin, step, tol, options
        As :func:`~repswitch.robustness.maps.region.gain_map`.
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
    check_choice(method, "method", METHODS)
    gains = [float(C) for C in gains]
    if not gains:
        raise ValueError("gains must contain at least one gain")
    backend = default_backend(kind) if backend is None else backend
    if method == "screened" and backend != "kyp":
        raise ValueError(f"method 'screened' needs the kyp backend (its multiplier programme is the screen), "
                         f"got backend {backend!r}")
    jobs = [_job(N, C, g, q, kind, backend, margin, method, step, tol, options) for g in gain_ats for C in gains]
    if cache is not None:
        Path(cache).mkdir(exist_ok=True)
    start = time.perf_counter()
    with _progress_bar(sum(len(_chain(j)) for j in jobs), progress) as bar:
        chains = _serial(jobs, cache, bar) if client is None else _on_client(client, jobs, cache, bar)
    rows = {g: [] for g in gain_ats}
    tasks = []
    for i, (job, results) in enumerate(zip(jobs, chains)):
        rows[job["gain_at"]].append(_row(job, results[-1]))
        tasks += [dict(r["task"], gain_at=job["gain_at"], C=job["C"], chain=i) for r in results]
    return MapRun(rows, tasks, time.perf_counter() - start)


def gain_map(N: int, gains, gain_at: str = "input", client=None, cache=None, progress: bool = True,
             **kwargs) -> list[dict]:
    """:func:`~repswitch.robustness.maps.region.gain_map` (same arguments, same rows) run as tasks by :func:`run_map`."""
    return run_map(N, gains, (gain_at,), client=client, cache=cache, progress=progress, **kwargs).rows[gain_at]


def _dwell_job(N, C, dwell, gain_at, q, form, margin, tol, h_min, budget, time_varying, start, interior,
               path) -> dict:
    """Everything that determines one row of the dwell grid."""
    return {"N": int(N), "C": float(C), "dwell": None if dwell is None else int(dwell), "gain_at": gain_at, "q": q,
            "kind": "dwell", "backend": "barrier", "method": "pieces", "form": form, "margin": float(margin),
            "tol": float(tol), "h_min": float(h_min), "budget": None if budget is None else float(budget),
            "time_varying": bool(time_varying), "start": start, "interior": bool(interior), "path": path}


def run_dwell_task(job: dict, cache=None) -> dict:
    """One row of the dwell grid (:func:`~repswitch.robustness.maps.dwell.dwell_gain_row`), through the cache: ``{"row",
    "task_seconds", "task"}`` with ``task`` as in :func:`run_task`."""
    key = task_key(job, ["dwell"], None)
    result, status = _load(cache, key)
    if result is None:
        start = time.perf_counter()
        row = dwell_gain_row(job["N"], job["C"], job["dwell"], job["q"], job["gain_at"], job["form"], job["margin"],
                             job["tol"], job["h_min"], job["budget"], job["time_varying"], start=job["start"],
                             interior=job["interior"], path=job["path"])
        result = {"row": row, "task_seconds": time.perf_counter() - start}
        _store(cache, key, job, ["dwell"], result)
    return dict(result, task={"legs": ["dwell"], "status": status, "computed": status != "hit",
                              "seconds": result["task_seconds"]})


def run_dwell_grid(Ns, gains, dwell=None, gain_at: str = "input", q=None, form: str = "auto",
                   margin: float = DWELL_MARGIN, tol: float = 0.001, h_min: float = 1e-4, budget=None,
                   time_varying: bool = False, start: str = "pieces", interior: bool = False, path=None, client=None,
                   cache=None, progress: bool = True) -> MapRun:
    """The dwell-time rows of :func:`~repswitch.robustness.maps.dwell.dwell_map` for every period in ``Ns`` and gain in
    ``gains``, as independent tasks (module docstring); ``rows`` is ``{N: rows of dwell_map}``.

    Parameters
    ----------
    Ns : sequence of int
        Periods of the PRC; the dwell of each is ``dwell`` if given, else ``N`` (the default law).
    gains, gain_at, q, form, margin, tol, h_min, budget, time_varying, start, interior, path
        As :func:`~repswitch.robustness.maps.dwell.dwell_map`.
    client, cache, progress
        As :func:`run_map`.  The tasks of the largest ``N`` (the dearest) are submitted first.
    """
    Ns = [check_int(N, "N", minimum=1) for N in Ns]
    gains = [float(C) for C in gains]
    if not Ns or not gains:
        raise ValueError("Ns and gains must each contain at least one value")
    check_start(start)  # before any task is submitted
    check_path(path)
    jobs = [_dwell_job(N, C, dwell, gain_at, q, form, margin, tol, h_min, budget, time_varying, start, interior, path)
            for N in sorted(Ns, reverse=True) for C in gains]
    if cache is not None:
        Path(cache).mkdir(exist_ok=True)
    start = time.perf_counter()
    with _progress_bar(len(jobs), progress) as bar:
        if client is None:
            results = []
            for job in jobs:
                results.append(run_dwell_task(job, cache))
                bar.update()
        else:
            from distributed import as_completed

            futures = [client.submit(run_dwell_task, job, cache, pure=False, priority=-i,
                                     key=f"dwell-N{job['N']}-C{job['C']:g}-{uuid.uuid4().hex[:8]}")
                       for i, job in enumerate(jobs)]
            for _ in as_completed(futures):
                bar.update()
            results = [f.result() for f in futures]
    rows = {N: [] for N in Ns}
    tasks = []
    for i, (job, result) in enumerate(zip(jobs, results)):
        rows[job["N"]].append(result["row"])
        tasks.append(dict(result["task"], N=job["N"], C=job["C"], chain=i))
    return MapRun(rows, tasks, time.perf_counter() - start)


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
