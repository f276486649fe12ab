"""Batch runs over whole collections: `python -m core batch INPUT... --out DIR`.

`run_batch` finds the scans (files, folders searched recursively, glob
patterns), runs detection (and optionally measurement and repair) on each
in a pool of worker processes or on a Dask distributed cluster, and writes,
under DIR with each input's relative path, the detect JSON and support
`.npy` (the contract of `python -m core detect`), the measurements and
repair outputs when asked for and a thumbnail PNG; then `summary.csv`,
`summary.jsonl` and `report.html`.

Faults stay local: an unreadable file, a scan with no axis, a timeout or a
worker that crashes becomes one row with its status and reason. Workers
compute and return the outputs' bytes; only this process writes files, each
to a temporary name renamed into place, so an interrupted batch leaves no
partial file. A per-scan record (`<scan>.batch.json`, written last) makes
runs resumable: a scan whose record shows the same input file (size and
modification time) and the same parameters is not redone.

The progress bar (tqdm) and the Dask client are command-line dependencies,
imported only when used: the Blender extension ships this package without
them.
"""

from __future__ import annotations

import csv
import glob
import hashlib
import io
import json
import math
import os
import signal
import sys
import tempfile
import threading
import time
import traceback
from collections import deque
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from .meshio import READABLE, WRITABLE

# Statuses of a row. A scan with one of DONE_STATUSES is not redone by a
# resumed run (the same input and parameters give the same answer);
# timeouts, crashes and unexpected errors are retried.
OK, NO_AXIS, INVALID = "ok", "no_axis", "invalid"
MEASURE_FAILED, REPAIR_FAILED = "measure_failed", "repair_failed"
TIMEOUT, CRASHED, ERROR = "timeout", "crashed", "error"
DONE_STATUSES = (OK, NO_AXIS, INVALID, MEASURE_FAILED, REPAIR_FAILED)

SUMMARY_COLUMNS = (
    "path", "status", "error", "vertices", "faces",
    "direction_x", "direction_y", "direction_z", "point_x", "point_y", "point_z",
    "confidence", "support_fraction", "source", "fill_faces", "coverage_before",
    "coverage_after", "seconds", "outputs",
)
# With --measure, each figure of `core.measure` adds a value and a +/- column
# (named with the unit: height_mm, height_mm_pm, capacity_l, rim_eve_share, ...)
# before "seconds".
# Rows below this confidence are marked in the report for a second look.
LOW_CONFIDENCE = 0.7
# A scan over --timeout stops at its next stage; one still running this long
# after is killed with its worker process.
KILL_GRACE = 10.0
# Tasks handed out ahead of the free workers (Dask): keeps the cluster busy
# without holding the whole collection's bytes in memory.
DASK_TASKS_PER_THREAD = 2
# Seconds to wait for a Dask scheduler before calling its address bad.
DASK_CONNECT_TIMEOUT = 20
BLAS_VARIABLES = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS",
                  "VECLIB_MAXIMUM_THREADS", "NUMEXPR_NUM_THREADS")


class BatchInterrupted(KeyboardInterrupt):
    """Ctrl+C during a batch: the finished rows were kept and summarised.

    Attributes
    ----------
    rows : list of dict
        The rows finished (or resumed) before the interruption.
    total : int
        Scans in the batch.
    """

    def __init__(self, rows, total):
        super().__init__(f"interrupted after {len(rows)} of {total} scans")
        self.rows, self.total = rows, total


# ---------------------------------------------------------------- inputs

def _search_root(pattern):
    """The folder a glob pattern's matches are reported relative to."""
    parts = Path(pattern).parts
    fixed = []
    for part in parts:
        if glob.has_magic(part):
            break
        fixed.append(part)
    return Path(*fixed) if fixed else Path(".")


def _inside(path, folder):
    try:
        path.resolve().relative_to(folder.resolve())
        return True
    except ValueError:
        return False


def collect_scans(inputs, out=None):
    """The scans named by INPUT arguments, each with the relative path shown for it.

    Parameters
    ----------
    inputs : list of str or Path
        Files (taken whatever their format: an unreadable one becomes a
        row), folders (searched recursively for the mesh formats of
        `core.meshio.READABLE`: PLY, OBJ, OFF, STL, glTF, GLB) or glob
        patterns (``**`` recurses; only mesh files among the matches count).
    out : Path, optional
        The output folder: never searched, so re-runs do not pick up outputs.

    Returns
    -------
    list of (Path, str)
        Each scan's path and its relative path (POSIX form), sorted by the
        latter, without duplicates.

    Raises
    ------
    ValueError
        An input that names nothing, or no scan found at all.
    """
    found = {}

    def add(path, relative):
        path = Path(path)
        if out is not None and _inside(path, out):
            return
        found.setdefault(path.resolve(), Path(relative).as_posix())

    for item in map(str, inputs):
        path = Path(item)
        if path.is_dir():
            for candidate in sorted(path.rglob("*")):
                if candidate.is_file() and candidate.suffix.lower() in READABLE:
                    add(candidate, candidate.relative_to(path))
        elif path.is_file():
            add(path, path.name)
        elif glob.has_magic(item):
            root = _search_root(item)
            matches = [Path(m) for m in sorted(glob.glob(item, recursive=True))]
            matches = [m for m in matches if m.is_file() and m.suffix.lower() in READABLE]
            if not matches:
                raise ValueError(f"{item}: no mesh file matches the pattern")
            for match in matches:
                add(match, match.relative_to(root))
        else:
            raise ValueError(f"{item}: no such file or folder")
    if not found:
        raise ValueError(f"no scans found ({', '.join(READABLE)} files)")
    return sorted(((path, rel) for path, rel in found.items()), key=lambda item: item[1])


def output_stems(relatives):
    """Output name stem (POSIX, without suffix) of each scan's relative path.

    `a/pot.ply` gives `a/pot`; when two inputs share a stem (`pot.ply` and
    `pot.obj`, or equal relative paths from two folders) each gets its
    suffix, then a number, appended.

    Parameters
    ----------
    relatives : list of str

    Returns
    -------
    list of str
    """
    plain = [str(Path(rel).with_suffix("")) for rel in relatives]
    counts = {}
    for stem in plain:
        counts[stem] = counts.get(stem, 0) + 1
    stems, taken = [], set()
    for rel, stem in zip(relatives, plain, strict=True):
        if counts[stem] > 1:
            suffix = Path(rel).suffix.lstrip(".").lower()
            stem = f"{stem}_{suffix}" if suffix else stem
        unique, n = stem, 1
        while unique in taken:
            n += 1
            unique = f"{stem}_{n}"
        taken.add(unique)
        stems.append(Path(unique).as_posix())
    return stems


def input_signature(path):
    """What identifies an input file's version: its size and modification time (ns)."""
    info = os.stat(path)
    return {"size": info.st_size, "mtime_ns": info.st_mtime_ns}


# ---------------------------------------------------------------- one scan (in a worker)

class _TimedOut(Exception):
    """Raised by the progress callback of a scan over its time limit."""


def _read_source(task, folder):
    """The scan's mesh through `core.meshio.read_mesh`, from its path or from shipped bytes."""
    from .meshio import read_mesh

    source = task["source"]
    if isinstance(source, bytes):
        path = Path(folder) / Path(task["path"]).name
        path.write_bytes(source)
        return read_mesh(path)
    return read_mesh(source)


def _mesh_bytes(folder, name, V, F):
    from .meshio import write_mesh

    path = Path(folder) / name
    write_mesh(path, V, F)
    return path.read_bytes()


def _npy_bytes(values):
    buffer = io.BytesIO()
    np.save(buffer, np.asarray(values, dtype=np.float64))
    return buffer.getvalue()


def _json_bytes(doc):
    from .outputs import json_text

    return json_text(doc).encode()


def _round(values, digits=6):
    return [round(float(x), digits) for x in values]


def process_scan(task):
    """Detect (and measure, repair) one scan; never raises for a bad scan.

    Runs in a worker process (or a Dask worker). Writes nothing: the
    outputs come back as bytes for the batch's own process to write.

    Parameters
    ----------
    task : dict
        ``path`` (str, for messages), ``rel`` (shown path), ``stem`` (output
        name stem), ``source`` (a path to read, or the file's bytes),
        ``parameters`` (see `batch_parameters`), ``timeout`` (seconds or
        None: the scan stops at its next stage once over it) and
        ``kill_after`` (seconds or None: the worker running the scan kills
        it then).

    Returns
    -------
    dict
        ``row`` (see `SUMMARY_COLUMNS`) and ``files``: relative output path
        to bytes.
    """
    from .progress import Cancelled

    started = time.perf_counter()
    timeout = task.get("timeout")
    row = empty_row(task["rel"])
    files = {}

    def check_time(fraction, message):
        if timeout is not None and time.perf_counter() - started > timeout:
            raise _TimedOut

    def finish(status, error=None):
        row.update(status=status, error=_one_line(error),
                   seconds=round(time.perf_counter() - started, 3))
        row["outputs"] = sorted(files)
        return {"row": row, "files": files}

    with tempfile.TemporaryDirectory(prefix="axisym-batch-") as folder:
        try:
            try:
                V, F = _read_source(task, folder)
            except ValueError as err:
                return finish(INVALID, str(err))
            row.update(vertices=len(V), faces=len(F))
            return _detect_and_repair(task, V, F, folder, files, row, check_time, finish)
        except (_TimedOut, Cancelled):
            files.clear()
            return finish(TIMEOUT, f"over the time limit of {timeout:g} s")
        except MemoryError:
            files.clear()
            return finish(ERROR, "out of memory")
        except Exception as err:  # a bug must not stop the batch: one row says what happened
            files.clear()
            where = traceback.extract_tb(err.__traceback__)[-1]
            return finish(ERROR, f"{type(err).__name__}: {err} "
                                 f"({Path(where.filename).name}:{where.lineno})")


def _detect_and_repair(task, V, F, folder, files, row, check_time, finish):
    from .detect import detect_axis
    from .progress import sub_progress
    from .repair import repair
    from .thumbnail import png_bytes, render_thumbnail

    params = task["parameters"]
    stem = task["stem"]
    try:
        found = detect_axis(V, F, rng=params["seed"],
                            progress=sub_progress(check_time, 0.0, 0.5))
    except ValueError as err:
        return finish(INVALID, str(err))
    files[f"{stem}.json"] = _json_bytes(found.to_json())
    files[f"{stem}.support.npy"] = _npy_bytes(found.support)
    row.update(confidence=round(float(found.confidence), 4),
               support_fraction=round(float(found.support_fraction), 4), source=found.source)
    if found.axis is not None:
        row.update(direction=_round(found.axis.direction), point=_round(found.axis.point))
    files[f"{stem}.png"] = png_bytes(render_thumbnail(V, F, found.support, found.axis))
    if found.axis is None:
        return finish(NO_AXIS, found.reason)
    measured = None
    if params["measure"]:
        from .measure import measure

        try:
            result = measure(V, F, found.axis, found.support_mask, units=params["units"],
                             refits=params["refits"], rng=params["seed"],
                             progress=sub_progress(check_time, 0.5, 0.75))
        except ValueError as err:
            measured = f"measure: {err}"
        else:
            files[f"{stem}.measure.json"] = _json_bytes(result.to_json())
            row["measurements"] = {name: None if figure is None else figure.to_json()
                                   for name, figure in result.figures.items()}
    mode = params["repair"]
    if mode is None:
        return finish(OK) if measured is None else finish(MEASURE_FAILED, measured)
    try:
        result = repair(V, F, found.axis, found.support_mask, mode=mode,
                        want_piece=params["piece"], want_profile=params["profile_svg"],
                        rng=params["seed"], progress=sub_progress(check_time, 0.75, 1.0))
    except ValueError as err:
        return finish(REPAIR_FAILED, str(err) if measured is None else f"{err}; {measured}")
    suffix = Path(task["path"]).suffix.lower()
    suffix = suffix if suffix in WRITABLE else ".ply"
    name = Path(stem).name
    files[f"{stem}.repaired{suffix}"] = _mesh_bytes(folder, f"{name}.repaired{suffix}",
                                                    *result.repaired)
    files[f"{stem}.fill{suffix}"] = _mesh_bytes(folder, f"{name}.fill{suffix}", *result.fill)
    if params["piece"] and result.piece is not None and len(result.piece[1]):
        files[f"{stem}.piece{suffix}"] = _mesh_bytes(folder, f"{name}.piece{suffix}",
                                                     *result.piece)
    if params["profile_svg"] and result.profile is not None:
        from .profile_svg import profile_svg

        files[f"{stem}.profile.svg"] = profile_svg(result.profile, title=name).encode()
    files[f"{stem}.repair.json"] = _json_bytes(result.summary())
    row["fill_faces"] = len(result.fill[1])
    if result.coverage is not None:
        row.update(coverage_before=round(float(result.coverage[0]), 4),
                   coverage_after=round(float(result.coverage[1]), 4))
    return finish(OK) if measured is None else finish(MEASURE_FAILED, measured)


def empty_row(rel):
    """A row with every field of `SUMMARY_COLUMNS` unset (axis fields as lists)."""
    return {"path": rel, "status": None, "error": None, "vertices": None, "faces": None,
            "direction": None, "point": None, "confidence": None, "support_fraction": None,
            "source": None, "fill_faces": None, "coverage_before": None,
            "coverage_after": None, "measurements": None, "seconds": None, "outputs": []}


def _one_line(text):
    return None if text is None else " ".join(str(text).split())


def _failed(task, status, error, seconds=None):
    row = empty_row(task["rel"])
    row.update(status=status, error=_one_line(error),
               seconds=None if seconds is None else round(seconds, 3))
    return {"row": row, "files": {}}


# ---------------------------------------------------------------- worker processes

def _worker_main(conn):
    """A worker process: run the tasks it is sent until it is sent None or its parent goes."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl+C is the batch process' to handle
    while True:
        try:
            message = conn.recv()
        except (EOFError, OSError):  # the process that started this one is gone
            return
        if message is None:
            return
        work, task = message
        conn.send(work(task))


@contextmanager
def _worker_environment(unset=()):
    """Children started here get one BLAS thread each, ignore Ctrl+C and lack `unset`."""
    saved = {name: os.environ.get(name) for name in (*BLAS_VARIABLES, *unset)}
    os.environ.update({name: "1" for name in BLAS_VARIABLES})
    for name in unset:
        os.environ.pop(name, None)
    main_thread = threading.current_thread() is threading.main_thread()
    handler = signal.signal(signal.SIGINT, signal.SIG_IGN) if main_thread else None
    try:
        yield
    finally:
        if main_thread:
            signal.signal(signal.SIGINT, handler)
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value


def _crash_reason(exitcode):
    if exitcode is not None and exitcode < 0:
        name = signal.Signals(-exitcode).name
        hint = " (out of memory?)" if -exitcode == signal.SIGKILL else ""
        return f"the worker process was killed by {name}{hint}"
    return f"the worker process exited with status {exitcode}"


class _Worker:
    """One worker process: runs a task at a time; a crash or a timeout ends it (``dead``)."""

    def __init__(self, context, unset=()):
        self.conn, child = context.Pipe()
        with _worker_environment(unset):
            self.process = context.Process(target=_worker_main, args=(child,), daemon=True)
            self.process.start()
        child.close()
        self.task = self.started = None
        self.dead = False
        self.idle_since = time.monotonic()

    def give(self, work, task):
        self.task, self.started = task, time.monotonic()
        self.conn.send((work, task))

    def deadline(self):
        """When the current task gets killed (`time.monotonic` seconds), or None."""
        if self.task is None or self.task.get("kill_after") is None:
            return None
        return self.started + self.task["kill_after"]

    def waitables(self):
        """What `multiprocessing.connection.wait` watches for the task's end."""
        return [self.conn, self.process.sentinel]

    def outcome(self, ready):
        """The current task's result once it is over (finished, crashed, killed), else None.

        Parameters
        ----------
        ready : set
            What `multiprocessing.connection.wait` returned.
        """
        task = self.task
        if self.conn in ready:
            try:
                result = self.conn.recv()
            except (EOFError, OSError):
                result = None
            if result is not None:
                self.task, self.idle_since = None, time.monotonic()
                return result
        seconds = time.monotonic() - self.started
        deadline = self.deadline()
        if self.conn in ready or self.process.sentinel in ready:
            self.process.join(timeout=5)
            result = _failed(task, CRASHED, _crash_reason(self.process.exitcode), seconds)
        elif deadline is not None and time.monotonic() >= deadline:
            self.process.kill()
            self.process.join(timeout=5)
            result = _failed(task, TIMEOUT, f"over the time limit of {task['timeout']:g} s "
                                            "(the worker was stopped)", seconds)
        else:
            return None
        self.conn.close()
        self.task, self.dead = None, True
        return result

    def stop(self, kill=False):
        if self.dead:
            return
        if kill:
            self.process.kill()
        else:
            try:
                self.conn.send(None)
            except OSError:
                pass
        self.process.join(timeout=5)
        if self.process.is_alive():
            self.process.kill()
            self.process.join()
        self.conn.close()
        self.dead = True


def _run_pool(tasks, jobs, work):
    """Yield (task, result) as `jobs` worker processes finish the tasks, in their order.

    A worker that dies takes only its current task with it (a `crashed`
    row) and is replaced; one still running its task ``kill_after``
    seconds after it started is killed (a `timeout` row). A worker gets
    its next task before the finished one is yielded: it computes while the
    caller writes the outputs.
    """
    import multiprocessing
    from multiprocessing.connection import wait

    # Spawned, not forked: a fork would copy this process' threads and locks.
    context = multiprocessing.get_context("spawn")
    pending = deque(tasks)
    if not pending:
        return
    workers = [_Worker(context) for _ in range(min(jobs, len(pending)))]
    finished = []
    try:
        while True:
            for index, worker in enumerate(workers):
                if worker.task is None and pending:
                    if worker.dead:
                        workers[index] = worker = _Worker(context)
                    task = pending.popleft()
                    try:
                        worker.give(work, task)
                    except OSError:  # it died idle: a fresh one takes the task
                        worker.stop(kill=True)
                        workers[index] = _Worker(context)
                        workers[index].give(work, task)
            yield from finished
            finished.clear()
            busy = [w for w in workers if w.task is not None]
            if not busy:
                return
            deadlines = [d for d in (w.deadline() for w in busy) if d is not None]
            wait_for = None if not deadlines else max(0.0, min(deadlines) - time.monotonic())
            ready = set(wait([x for w in busy for x in w.waitables()], timeout=wait_for))
            for worker in busy:
                task = worker.task
                result = worker.outcome(ready)
                if result is not None:
                    finished.append((task, result))
    finally:
        for worker in workers:
            worker.stop(kill=worker.task is not None)


# ---------------------------------------------------------------- scan processes of a Dask worker

# Idle scan processes of this process (a Dask worker), the lock guarding
# them, and the lock serialising their start (it changes os.environ).
_idle_scan_processes = []
_scan_process_lock = threading.Lock()
_scan_process_start_lock = threading.Lock()
_scan_process_reaper = None
# A scan process idle this long (seconds) is stopped: the cluster gets its memory back.
SCAN_PROCESS_IDLE = 60.0
# Set by Dask's nanny for its own memory accounting; it makes glibc return
# freed memory at once, so the scan's large numpy temporaries fault their
# pages in again and again (measured: 7x the page faults, 1.7x the CPU).
DASK_MALLOC_VARIABLES = ("MALLOC_TRIM_THRESHOLD_",)


@contextmanager
def _children_allowed():
    """Let a daemonic process (a Dask worker, by default) start a scan process.

    multiprocessing refuses children to daemonic processes lest they be
    orphaned; a scan process is a daemon of its own parent and leaves as
    soon as its parent's end of the pipe closes.
    """
    import multiprocessing

    config = multiprocessing.current_process()._config
    daemon = config.pop("daemon", None)
    try:
        yield
    finally:
        if daemon is not None:
            config["daemon"] = daemon


def _stop_idle_scan_processes():
    while True:
        time.sleep(SCAN_PROCESS_IDLE / 4)
        with _scan_process_lock:
            now = time.monotonic()
            stale = [w for w in _idle_scan_processes if now - w.idle_since > SCAN_PROCESS_IDLE]
            for worker in stale:
                _idle_scan_processes.remove(worker)
        for worker in stale:
            worker.stop()


def _checkout_scan_process():
    """An idle scan process of this process, or a new one."""
    import multiprocessing

    global _scan_process_reaper
    with _scan_process_lock:
        while _idle_scan_processes:
            worker = _idle_scan_processes.pop()
            if worker.process.is_alive():
                return worker
            worker.stop(kill=True)
        if _scan_process_reaper is None:
            _scan_process_reaper = threading.Thread(target=_stop_idle_scan_processes,
                                                    name="axisym-scan-reaper", daemon=True)
            _scan_process_reaper.start()
    with _scan_process_start_lock, _children_allowed():
        return _Worker(multiprocessing.get_context("spawn"), unset=DASK_MALLOC_VARIABLES)


def run_in_scan_process(work, task):
    """Run ``work(task)`` in a scan process of this process (a Dask task); never raises.

    The scan process has one BLAS thread and glibc's default allocator
    settings whatever the Dask worker's environment, and is killed when the
    task runs ``task["kill_after"]`` seconds: `--timeout` is a real limit
    on a cluster too. A scan that kills its process is one `crashed` row;
    the Dask worker lives on. Scan processes are reused by later tasks.

    Parameters
    ----------
    work : callable
        The per-scan function (see `run_batch`).
    task : dict
        See `process_scan`.

    Returns
    -------
    dict
        ``row`` and ``files``, as `process_scan`.
    """
    from multiprocessing.connection import wait

    worker = _checkout_scan_process()
    try:
        worker.give(work, task)
    except OSError:  # it died idle: a fresh one takes the task
        worker.stop(kill=True)
        worker = _checkout_scan_process()
        worker.give(work, task)
    try:
        while True:
            deadline = worker.deadline()
            wait_for = None if deadline is None else max(0.0, deadline - time.monotonic())
            result = worker.outcome(set(wait(worker.waitables(), timeout=wait_for)))
            if result is not None:
                break
    except BaseException:  # the task was cancelled: its scan must not run on
        worker.stop(kill=True)
        raise
    if not worker.dead:
        with _scan_process_lock:
            _idle_scan_processes.append(worker)
    return result


# ---------------------------------------------------------------- Dask client

def code_fingerprint():
    """A short hash of this `core` package's source: equal on machines running the same code."""
    digest = hashlib.sha256()
    for path in sorted(Path(__file__).parent.glob("*.py")):
        digest.update(path.name.encode() + b"\0" + path.read_bytes())
    return digest.hexdigest()[:16]


def _check_cluster(client, address):
    """Refuse a cluster whose scheduler or workers cannot run this code (one clear line)."""
    here = code_fingerprint()
    hint = ("start 'dask scheduler' and 'dask worker' with the same AxiSym on their Python "
            "path (PYTHONPATH=<AxiSym folder>)")
    try:
        client.run_on_scheduler(code_fingerprint)
    except Exception as err:
        raise ValueError(f"the Dask scheduler at {address} cannot load AxiSym's code "
                         f"({_one_line(err)[:120]}); {hint}") from None
    try:
        found = client.run(code_fingerprint)
    except Exception as err:
        raise ValueError(f"the Dask workers of {address} cannot load AxiSym's code "
                         f"({_one_line(err)[:120]}); {hint}") from None
    other = sorted(worker for worker, fingerprint in found.items() if fingerprint != here)
    if other:
        raise ValueError(f"{len(other)} Dask worker(s) of {address} run other AxiSym code than "
                         f"this client (e.g. {other[0]}); {hint}")


def _run_dask(tasks, address, work):
    """Yield (task, result) as the workers of the Dask cluster at `address` finish them.

    Connects and checks the cluster at once (a bad address raises
    ValueError before any work). The client ships each scan's bytes to the
    cluster (the workers need no access to the input files) and receives the
    outputs back. Each task runs its scan in a child process of the Dask
    worker (`run_in_scan_process`): a scan over its time limit is killed, a
    scan that crashes is one `crashed` row. A Dask worker that dies itself
    is Dask's to retry; a task that kills every worker it runs on
    (``KilledWorker``) becomes a `crashed` row.
    """
    try:
        from distributed import Client
    except ImportError as err:
        raise ValueError("--scheduler needs Dask distributed: pip install 'dask[distributed]'"
                         ) from err
    try:
        client = Client(address, timeout=DASK_CONNECT_TIMEOUT, set_as_default=False)
    except (OSError, TimeoutError) as err:
        raise ValueError(f"cannot reach the Dask scheduler at {address} ({err})") from err
    try:
        _check_cluster(client, address)
    except BaseException:
        client.close()
        raise
    return _dask_results(client, tasks, work)


def _dask_results(client, tasks, work):
    from distributed import as_completed
    from distributed.scheduler import KilledWorker

    pending = deque(tasks)
    running = {}
    finished = None
    try:
        window = max(1, DASK_TASKS_PER_THREAD * max(1, sum(client.nthreads().values())))

        def fill():
            """Submit tasks up to the window; yield rows of inputs that cannot be read."""
            nonlocal finished
            while pending and len(running) < window:
                task = dict(pending.popleft())
                try:
                    task["source"] = Path(task["source"]).read_bytes()
                except OSError as err:
                    yield task, _failed(task, INVALID, f"{task['rel']}: {err.strerror}")
                    continue
                future = client.submit(run_in_scan_process, work, task, pure=False)
                running[future] = task
                if finished is None:
                    finished = as_completed([future], loop=client.loop)
                else:
                    finished.add(future)

        yield from fill()
        for future in finished or ():
            task = running.pop(future)
            try:
                result = future.result()
            except KilledWorker as err:
                result = _failed(task, CRASHED, f"every worker that ran it died ({err})")
            except Exception as err:
                result = _failed(task, CRASHED, f"{type(err).__name__}: {err}")
            yield from fill()  # the cluster computes on while this scan's outputs are written
            yield task, result
    finally:
        for future in running:
            future.cancel()
        client.close()


# ---------------------------------------------------------------- writing

def batch_parameters(*, repair=None, piece=False, profile_svg=False, measure=False,
                     units="mm", refits=8, seed=0):
    """The parameters that decide a scan's outputs (compared when resuming)."""
    from .repair import MODES

    if repair is not None and repair not in MODES:
        raise ValueError(f"unknown repair mode {repair!r} (use one of {', '.join(MODES)})")
    if (piece or profile_svg) and repair is None:
        raise ValueError("--piece and --profile-svg need --repair rotate or --repair revolve")
    if measure and (not isinstance(units, str) or not units.strip()):
        raise ValueError("--units must name a unit, e.g. mm")
    if measure and (not isinstance(refits, int) or refits < 0):
        raise ValueError("--refits must be 0 or more")
    doc = {"repair": repair, "piece": bool(piece), "profile_svg": bool(profile_svg),
           "measure": bool(measure), "seed": int(seed)}
    if measure:  # the units and refits change nothing without measurements
        doc.update(units=units.strip(), refits=int(refits))
    return doc


def summary_columns(parameters):
    """The CSV columns of a batch run with these parameters (see `SUMMARY_COLUMNS`)."""
    if not parameters.get("measure"):
        return SUMMARY_COLUMNS
    at = SUMMARY_COLUMNS.index("seconds")
    extra = []
    for name, unit in _measure_units(parameters["units"]):
        extra += [f"{name}_{unit}", f"{name}_{unit}_pm"]
    return (*SUMMARY_COLUMNS[:at], *extra, *SUMMARY_COLUMNS[at:])


def _measure_units(units):
    """(figure name, unit in column names) for every figure of `core.measure`."""
    from .measure import (
        LENGTH_FIGURES,
        SHARE_FIGURES,
        THICKNESS_STATS,
        VOLUME_FIGURES,
        volume_unit,
    )

    lengths = (*LENGTH_FIGURES, *(f"wall_thickness_{stat}" for stat in THICKNESS_STATS))
    volume = volume_unit(units)[0].replace("^", "")
    return ([(name, units) for name in lengths] + [(name, volume) for name in VOLUME_FIGURES]
            + [(name, "share") for name in SHARE_FIGURES])


def _record_path(out, stem):
    return Path(out) / f"{stem}.batch.json"


def _resumable_row(out, stem, signature, parameters):
    """The stored row of a scan already done with this input and these parameters, or None."""
    path = _record_path(out, stem)
    try:
        record = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    if not isinstance(record, dict) or record.get("input") != signature \
            or record.get("parameters") != parameters:
        return None
    row = record.get("row")
    if not isinstance(row, dict) or row.get("status") not in DONE_STATUSES:
        return None
    if not all((Path(out) / name).is_file() for name in row.get("outputs", [])):
        return None
    return row


def _csv_cell(value):
    if value is None:
        return ""
    if isinstance(value, float):
        return f"{value:.6g}"
    return value


def summary_csv(rows, parameters):
    """The rows as CSV text with the columns of `summary_columns(parameters)`."""
    columns = summary_columns(parameters)
    figures = _measure_units(parameters["units"]) if parameters.get("measure") else []
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(columns)
    for row in rows:
        flat = dict(row)
        for name in ("direction", "point"):
            values = row.get(name) or [None, None, None]
            flat.update({f"{name}_{axis}": v for axis, v in zip("xyz", values, strict=True)})
        measured = row.get("measurements") or {}
        for name, unit in figures:
            figure = measured.get(name) or {}
            flat[f"{name}_{unit}"] = figure.get("value")
            flat[f"{name}_{unit}_pm"] = figure.get("plusminus")
        flat["outputs"] = " ".join(row.get("outputs") or [])
        writer.writerow([_csv_cell(flat.get(column)) for column in columns])
    return buffer.getvalue()


def summary_jsonl(rows):
    """The rows as JSON lines, one object per scan."""
    return "".join(json.dumps(row, sort_keys=True) + "\n" for row in rows)


def _write_summaries(out, rows, parameters):
    """summary.csv, summary.jsonl and report.html, replaced together."""
    from .outputs import OutputSet
    from .report import report_html

    with OutputSet() as staged:
        staged.text(Path(out) / "summary.csv", summary_csv(rows, parameters))
        if rows:
            staged.text(Path(out) / "summary.jsonl", summary_jsonl(rows))
        else:  # interrupted before any scan finished: no lines (and no stale ones)
            (Path(out) / "summary.jsonl").unlink(missing_ok=True)
        staged.text(Path(out) / "report.html",
                    report_html(rows, parameters, low_confidence=LOW_CONFIDENCE))


def _progress_bar(total, done, quiet):
    from tqdm import tqdm

    return tqdm(total=total, initial=done, unit="scan", file=sys.stderr, disable=quiet,
                dynamic_ncols=True, smoothing=0.1)


def run_batch(paths, out, *, repair=None, piece=False, profile_svg=False, measure=False,
              units="mm", refits=8, jobs=None, scheduler=None, timeout=None, force=False,
              seed=0, quiet=False, work=None):
    """Detect (measure, repair) every scan of a collection; write outputs, summaries, report.

    Parameters
    ----------
    paths : list of str or Path
        Files, folders (searched recursively for mesh files) or glob
        patterns (see `collect_scans`).
    out : str or Path
        Output folder; each scan's outputs go to its relative path there.
    repair : {None, "rotate", "revolve"}
        Also repair each scan that has an axis, in this mode.
    piece, profile_svg : bool
        With `repair`: also write the missing piece / the profile drawing.
    measure : bool
        Also measure each scan with an axis (`core.measure.measure`): the
        figures go to ``<scan>.measure.json`` and to summary columns.
    units : str
        With `measure`: the unit of the mesh coordinates.
    refits : int
        With `measure`: axis refits behind each figure's +/-.
    jobs : int, optional
        Worker processes (default: the number of cores), one BLAS thread each.
    scheduler : str, optional
        Address of a Dask distributed scheduler (``tcp://host:8786``): run
        the scans on its workers instead of a local pool.
    timeout : float, optional
        Seconds per scan; a scan over it becomes a `timeout` row.
    force : bool
        Redo scans that a previous run finished.
    seed : int
        Random seed of every scan (the same seed, the same answers).
    quiet : bool
        No progress bar on stderr.
    work : callable, optional
        The per-scan function (default `process_scan`): task dict in, dict
        with ``row`` and ``files`` out. Must be importable by the workers.

    Returns
    -------
    list of dict
        One row per scan in the order of their relative paths; see
        `SUMMARY_COLUMNS` (``direction`` and ``point`` are lists;
        ``measurements`` maps each figure to its value, +/- and unit, or None).

    Raises
    ------
    ValueError
        Bad arguments: inputs that name nothing, an output folder that is a
        file, a bad repair mode, jobs < 1, an unreachable scheduler.
    BatchInterrupted
        Ctrl+C: the finished rows were written to the summaries first.
    """
    parameters = batch_parameters(repair=repair, piece=piece, profile_svg=profile_svg,
                                  measure=measure, units=units, refits=refits, seed=seed)
    if jobs is not None and jobs < 1:
        raise ValueError(f"--jobs must be at least 1, not {jobs}")
    if timeout is not None and not (timeout > 0 and math.isfinite(timeout)):
        raise ValueError(f"--timeout must be a positive number of seconds, not {timeout}")
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {out}: exists and is not a folder")
    scans = collect_scans(paths, out=out)
    inputs = {path for path, _ in scans}
    work = process_scan if work is None else work
    jobs = jobs or len(os.sched_getaffinity(0))

    rows = {}
    tasks = []
    for (path, rel), stem in zip(scans, output_stems([rel for _, rel in scans]), strict=True):
        task = {"path": str(path), "rel": rel, "stem": stem, "source": str(path),
                "parameters": parameters, "timeout": timeout,
                "kill_after": None if timeout is None else timeout + KILL_GRACE}
        try:
            task["signature"] = input_signature(path)
        except OSError as err:
            rows[rel] = _failed(task, INVALID, f"{rel}: {err.strerror}")["row"]
            continue
        done = None if force else _resumable_row(out, stem, task["signature"], parameters)
        if done is not None:
            rows[rel] = done
        else:
            tasks.append(task)

    def ordered():
        return [rows[rel] for _, rel in scans if rel in rows]

    # Largest files first: the longest scans start early and no worker idles
    # through a long last one.
    tasks.sort(key=lambda task: -task["signature"]["size"])
    runner = _run_dask(tasks, scheduler, work) if scheduler else _run_pool(tasks, jobs, work)
    out.mkdir(parents=True, exist_ok=True)
    bar = _progress_bar(len(scans), len(rows), quiet)
    try:
        for task, result in runner:
            with _interrupt_deferred():  # a scan's outputs on disk and its row go together
                row = _store(out, task, result, inputs, parameters)
                rows[task["rel"]] = row
            bar.update(1)
            if row["status"] != OK and not quiet:
                bar.write(_problem_line(row), file=sys.stderr)
    except KeyboardInterrupt:
        runner.close()
        bar.close()
        _write_summaries(out, ordered(), parameters)
        raise BatchInterrupted(ordered(), len(scans)) from None
    finally:
        bar.close()
    _write_summaries(out, ordered(), parameters)
    return ordered()


@contextmanager
def _interrupt_deferred():
    """Ctrl+C during the block takes effect when it ends (main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught = []
    previous = signal.signal(signal.SIGINT, lambda number, frame: caught.append(frame))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        if caught and callable(previous):
            previous(signal.SIGINT, caught[0])
        elif caught and previous == signal.SIG_DFL:
            signal.raise_signal(signal.SIGINT)


def _problem_line(row):
    """`path: status: reason`, without the file name the reader's message repeats."""
    reason = row["error"] or ""
    name = Path(row["path"]).name
    if reason.startswith(f"{name}: "):
        reason = reason[len(name) + 2:]
    return f"{row['path']}: {row['status']}: {reason}"


def _store(out, task, result, inputs, parameters):
    """Write a finished scan's outputs and its record, all or none; return its row.

    The record (what makes the scan resumable) is renamed into place last.
    """
    from .outputs import OutputSet

    row = result["row"]
    try:
        targets = {name: out / name for name in result["files"]}
        clash = [str(p) for p in targets.values() if p.resolve() in inputs]
        if clash:
            raise ValueError(f"would overwrite the input {clash[0]}")
        with OutputSet() as staged:
            for name, data in result["files"].items():
                targets[name].parent.mkdir(parents=True, exist_ok=True)
                staged.bytes(targets[name], data)
            if row["status"] in DONE_STATUSES:
                record = _record_path(out, task["stem"])
                record.parent.mkdir(parents=True, exist_ok=True)
                staged.json(record, {"input": task["signature"], "parameters": parameters,
                                     "row": row})
    except (OSError, ValueError) as err:
        reason = err.strerror if isinstance(err, OSError) and err.strerror else str(err)
        row = dict(row, status=ERROR, error=f"outputs not written: {reason}", outputs=[])
    return row


# ---------------------------------------------------------------- command line

def add_parser(commands):
    """Add the `batch` subcommand to the `python -m core` subparsers."""
    from .command import add_common_options

    parser = commands.add_parser(
        "batch", help="detect (and repair) every scan of a collection; summary and report",
        description="Run detection, and optionally repair, over many scans. Writes per scan "
                    "(under DIR, at the input's relative path) the detect JSON, the support "
                    ".npy, a thumbnail PNG and the repair outputs; then summary.csv, "
                    "summary.jsonl and report.html. Scans already done with the same input "
                    "and parameters are skipped. Exit status: 0 every scan was processed "
                    "(whatever its result), 2 bad arguments, 130 interrupted.")
    parser.add_argument("inputs", nargs="+", metavar="INPUT",
                        help="files, folders (searched recursively for PLY/OBJ/OFF/STL/glTF/GLB) "
                             "or glob patterns (quote them; ** recurses)")
    parser.add_argument("--out", type=Path, required=True, metavar="DIR",
                        help="output folder")
    parser.add_argument("--repair", choices=("rotate", "revolve"),
                        help="also repair every scan with an axis, in this mode")
    parser.add_argument("--piece", action="store_true",
                        help="with --repair: also the missing piece as a watertight solid")
    parser.add_argument("--profile-svg", action="store_true",
                        help="with --repair: also the profile drawing (SVG)")
    parser.add_argument("--measure", action="store_true",
                        help="also measure every scan with an axis (diameters, height, wall, "
                             "capacity, EVE, each with +/-): <scan>.measure.json and summary "
                             "columns")
    parser.add_argument("--units", default="mm",
                        help="with --measure: unit of the mesh coordinates (default mm)")
    parser.add_argument("--refits", type=int, default=8,
                        help="with --measure: axis refits behind the +/- (default 8)")
    parser.add_argument("--jobs", type=int, metavar="N",
                        help="worker processes (default: the number of cores)")
    parser.add_argument("--scheduler", metavar="ADDRESS",
                        help="run on the Dask distributed cluster of this scheduler "
                             "(e.g. tcp://10.0.0.5:8786) instead of local processes")
    parser.add_argument("--timeout", type=float, metavar="S",
                        help="seconds per scan; slower scans get status 'timeout'")
    parser.add_argument("--force", action="store_true", help="redo scans already done")
    parser.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    add_common_options(parser)
    parser.set_defaults(run=run_command)
    return parser


def run_command(args):
    """The `batch` subcommand: exit status 0 when every scan was processed, 130 on Ctrl+C."""
    from .command import EXIT_INTERRUPTED, EXIT_OK

    try:
        rows = run_batch(args.inputs, args.out, repair=args.repair, piece=args.piece,
                         profile_svg=args.profile_svg, measure=args.measure, units=args.units,
                         refits=args.refits, jobs=args.jobs, scheduler=args.scheduler,
                         timeout=args.timeout, force=args.force, seed=args.seed,
                         quiet=args.quiet)
    except BatchInterrupted as stop:
        print(f"interrupted: {len(stop.rows)} of {stop.total} scans done and summarised in "
              f"{args.out}; run the same command again to finish", file=sys.stderr)
        return EXIT_INTERRUPTED
    if not args.quiet:
        counts = {}
        for row in rows:
            counts[row["status"]] = counts.get(row["status"], 0) + 1
        told = ", ".join(f"{n} {status}" for status, n in sorted(counts.items()))
        print(f"{len(rows)} scans: {told}; report: {args.out / 'report.html'}", file=sys.stderr)
    return EXIT_OK
