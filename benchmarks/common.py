"""What every benchmark script shares: the machine line, timing, tables and writing results.

Results go to ``benchmarks/results/`` as Markdown, each table headed by the
machine it ran on and the command that made it, so a figure can be traced
and re-measured.
"""

from __future__ import annotations

import atexit
import importlib.util
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import scipy

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results"


def machine():
    """One line naming the machine: cores, architecture, Python, numpy, scipy, threads, load.

    Returns
    -------
    str
        E.g. ``2 cores (x86_64), Python 3.11.7, numpy 1.26.4, scipy 1.17.1,
        OMP_NUM_THREADS=1, load average 2.9``.
    """
    load = f", load average {os.getloadavg()[0]:.1f}" if hasattr(os, "getloadavg") else ""
    return (f"{os.cpu_count()} cores ({platform.machine()}), Python "
            f"{platform.python_version()}, numpy {np.__version__}, scipy {scipy.__version__}, "
            f"OMP_NUM_THREADS={os.environ.get('OMP_NUM_THREADS', 'unset')}{load}")


def command(script, argv=None):
    """The command line that reproduces this run, from the repository root.

    Parameters
    ----------
    script : str
        The script's file name inside ``benchmarks/``, e.g. ``"nicp_speed.py"``.
    argv : list of str, optional
        The arguments given; None means those of this process.
    """
    args = sys.argv[1:] if argv is None else list(argv)
    return " ".join(["python", f"benchmarks/{script}", *args])


def load_addon(package_name="axisym", *, unregister_at_exit=False):
    """Import the extension from this source tree under `package_name` and register it.

    For scripts run inside Blender (renders, the stall benchmark).

    Parameters
    ----------
    package_name : str
        The name the package is imported as (its modules are then
        ``package_name.axisym_addon...``).
    unregister_at_exit : bool
        Unregister when the process ends (a bpy process with classes still
        registered hangs at exit); otherwise the caller unregisters.

    Returns
    -------
    module
        The registered package.
    """
    spec = importlib.util.spec_from_file_location(
        package_name, ROOT / "__init__.py", submodule_search_locations=[str(ROOT)])
    package = importlib.util.module_from_spec(spec)
    sys.modules[package_name] = package
    spec.loader.exec_module(package)
    package.register()
    if unregister_at_exit:
        atexit.register(package.unregister)
    return package


def run_child(script, *args):
    """Run ``script --child args...`` in a fresh Python process and return its stdout.

    A fresh process per measured row keeps one row's memory peak and caches
    out of the next. Exits the benchmark with the child's stderr if it fails.
    """
    proc = subprocess.run([sys.executable, str(script), "--child", *map(str, args)],
                          capture_output=True, text=True, cwd=ROOT)
    if proc.returncode != 0:
        print(proc.stderr, file=sys.stderr)
        raise SystemExit(f"the child run {args} failed")
    return proc.stdout


def median_time(repeats, function, *args, **kwargs):
    """Median wall-clock seconds of `repeats` calls of ``function(*args, **kwargs)``.

    Returns
    -------
    seconds : float
    value
        What the last call returned.
    """
    times = []
    value = None
    for _ in range(max(int(repeats), 1)):
        start = time.perf_counter()
        value = function(*args, **kwargs)
        times.append(time.perf_counter() - start)
    return float(np.median(times)), value


def markdown_table(header, rows):
    """Lines of a Markdown table.

    Parameters
    ----------
    header : sequence of str
        Column titles.
    rows : iterable of sequences
        Cells, already formatted (anything ``str`` turns into text).

    Returns
    -------
    list of str
    """
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(cell) for cell in row) + " |" for row in rows]
    return lines


def write_result(path, text):
    """Write `text` to `path` whole or not at all, and say where.

    The text goes to a temporary file beside `path` that then replaces it, so
    an interrupted run never leaves half a table behind.

    Parameters
    ----------
    path : str or Path
        Target file; a bare name is taken inside ``benchmarks/results/``.
    text : str

    Returns
    -------
    Path
        The file written.
    """
    path = Path(path)
    if path.parent == Path("."):
        path = RESULTS / path
    path.parent.mkdir(parents=True, exist_ok=True)
    if not text.endswith("\n"):
        text += "\n"
    handle, temporary = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(handle, "w", encoding="utf-8") as stream:
            stream.write(text)
        os.replace(temporary, path)
    except BaseException:
        Path(temporary).unlink(missing_ok=True)
        raise
    shown = path.resolve()
    print(f"written to {shown.relative_to(ROOT) if shown.is_relative_to(ROOT) else shown}")
    return path
