"""The exit contract of every `python -m core` subcommand, in one place.

A subcommand is a function ``run(args) -> int`` set on its parser with
``parser.set_defaults(run=run)``; `cli.main` runs it through `run_command`,
which turns every way it can end into one exit code and at most one line on
stderr:

========  ==========================================================
code      meaning
========  ==========================================================
0         it ran (an axis found, or reliably not found)
2         bad input or arguments: the line names the file and the problem
3         the analysis failed on a valid input (an algorithm could not finish)
130       interrupted (Ctrl+C or SIGTERM); no partial file is left
========  ==========================================================

Library warnings raised while the command runs are collected once each
(`warning_notes`) for the command to put in its report; ``--verbose`` also
shows them on stderr, with a traceback for failures.
"""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import traceback
import warnings

import numpy as np

EXIT_OK = 0
EXIT_BAD_INPUT = 2
EXIT_ANALYSIS_FAILED = 3
EXIT_INTERRUPTED = 130


class BadInput(ValueError):
    """Bad input or arguments (exit 2). Plain `ValueError` and `OSError` count too."""


class AnalysisFailed(RuntimeError):
    """The analysis could not finish on a valid input (exit 3)."""


_warnings = []


def warning_notes():
    """The distinct library warnings of the running command, as "warning: ..." lines.

    Returns
    -------
    list of str
        One line per distinct message, in the order first seen.
    """
    return list(_warnings)


def add_common_options(parser):
    """Add ``--quiet`` and ``--verbose`` to a subcommand's parser."""
    parser.add_argument("--quiet", action="store_true", help="no progress on stderr")
    parser.add_argument("--verbose", action="store_true",
                        help="also show library warnings and, on failure, the traceback")


def _one_line(err):
    text = " ".join(str(err).split())
    return text or type(err).__name__


def _os_error_line(err):
    where = err.filename if err.filename is not None else ""
    what = err.strerror or _one_line(err)
    return f"{where}: {what}" if where else what


class _Terminated(KeyboardInterrupt):
    """SIGTERM, raised as an interrupt so that cleanup code runs as for Ctrl+C."""


def _raise_terminated(signum, frame):
    raise _Terminated()


@contextlib.contextmanager
def _native_output_quieted(quiet):
    """Keep native libraries' prints out of stdout (where JSON goes).

    Python's own `sys.stdout`/`sys.stderr` keep writing to the real streams
    (through duplicated descriptors); what C/C++ code writes to descriptor 1
    goes to stderr, or nowhere with `quiet`.
    """
    try:
        sys.stdout.flush()
        sys.stderr.flush()
        fd_out, fd_err = sys.stdout.fileno(), sys.stderr.fileno()
    except (AttributeError, OSError, ValueError):  # streams without descriptors (embedded)
        yield
        return
    if fd_out != 1 or fd_err != 2:
        yield
        return
    saved_out, saved_err = os.dup(1), os.dup(2)
    old_stdout, old_stderr = sys.stdout, sys.stderr
    sys.stdout = os.fdopen(os.dup(saved_out), "w", encoding=old_stdout.encoding,
                           errors=old_stdout.errors, newline=None)
    sys.stderr = os.fdopen(os.dup(saved_err), "w", encoding=old_stderr.encoding,
                           errors="backslashreplace", newline=None)
    devnull = os.open(os.devnull, os.O_WRONLY) if quiet else None
    try:
        os.dup2(devnull if quiet else saved_err, 1)
        if quiet:
            os.dup2(devnull, 2)
        yield
    finally:
        for stream in (sys.stdout, sys.stderr):
            with contextlib.suppress(OSError, ValueError):
                stream.flush()
        replaced = sys.stdout, sys.stderr
        sys.stdout, sys.stderr = old_stdout, old_stderr
        for stream in replaced:
            with contextlib.suppress(OSError, ValueError):
                stream.close()
        os.dup2(saved_out, 1)
        os.dup2(saved_err, 2)
        os.close(saved_out)
        os.close(saved_err)
        if devnull is not None:
            os.close(devnull)


def run_command(run, args):
    """Run a subcommand under the exit contract.

    Parameters
    ----------
    run : callable
        ``run(args) -> int`` (None counts as `EXIT_OK`); raises
        `BadInput`/`ValueError`/`OSError` for bad input, `AnalysisFailed` (or
        anything else) when the analysis fails.
    args : argparse.Namespace
        Its ``quiet`` and ``verbose`` attributes (default False) are honoured.

    Returns
    -------
    int
        One of the ``EXIT_*`` codes.
    """
    verbose = bool(getattr(args, "verbose", False))
    quiet = bool(getattr(args, "quiet", False)) and not verbose
    _warnings.clear()

    def record(message, category, filename, lineno, file=None, line=None):
        text = f"warning: {category.__name__}: {_one_line(message)}"
        if text not in _warnings:
            _warnings.append(text)
            if verbose:
                print(text, file=sys.stderr)

    previous_term = None
    with contextlib.suppress(ValueError):  # not the main thread: leave SIGTERM alone
        previous_term = signal.signal(signal.SIGTERM, _raise_terminated)
    try:
        with warnings.catch_warnings(), _native_output_quieted(quiet):
            warnings.simplefilter("always")
            warnings.showwarning = record
            try:
                code = run(args)
                return EXIT_OK if code is None else int(code)
            except KeyboardInterrupt as err:
                how = "terminated" if isinstance(err, _Terminated) else "interrupted"
                print(f"{how}: stopped; no partial file left", file=sys.stderr)
                return EXIT_INTERRUPTED
            except Exception as err:  # every failure becomes one exit code and one line
                _show_traceback(verbose)
                code, line = _failure(err, verbose)
                print(line, file=sys.stderr)
                return code
    finally:
        if previous_term is not None:
            signal.signal(signal.SIGTERM, previous_term)


def _failure(err, verbose):
    """The exit code and the stderr line for an exception a subcommand raised."""
    if isinstance(err, AnalysisFailed):
        return EXIT_ANALYSIS_FAILED, f"analysis failed: {_one_line(err)}"
    if isinstance(err, np.linalg.LinAlgError):  # a ValueError, but never the input's fault
        return EXIT_ANALYSIS_FAILED, f"analysis failed: LinAlgError: {_one_line(err)}"
    if isinstance(err, ValueError):
        return EXIT_BAD_INPUT, f"error: {_one_line(err)}"
    if isinstance(err, OSError):
        return EXIT_BAD_INPUT, f"error: {_os_error_line(err)}"
    if isinstance(err, MemoryError):
        return EXIT_ANALYSIS_FAILED, ("analysis failed: out of memory (try a decimated copy "
                                      "of the mesh)")
    # An algorithm that could not finish on a valid input.
    return EXIT_ANALYSIS_FAILED, (f"analysis failed: {type(err).__name__}: {_one_line(err)}"
                                  + ("" if verbose else " (--verbose shows where)"))


def _show_traceback(verbose):
    if verbose:
        traceback.print_exc(file=sys.stderr)
