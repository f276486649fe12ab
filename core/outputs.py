"""Output files that are checked before any work and written whole or not at all.

`check_outputs` refuses a set of output paths before the analysis starts
(missing or unwritable folder, a directory or device in the way, two outputs
on one file, an output on an input, an unknown extension). `OutputSet`
writes every file to a temporary file in its target folder, flushes it to
disk and checks it, and renames all of them over their targets only when
all are ready: on an error, Ctrl+C or SIGTERM (which `core.command` raises
as an interrupt) the temporary files are removed and no target is touched.

Example
-------
>>> with OutputSet() as out:                                   # doctest: +SKIP
...     out.json(Path("axis.json"), doc)
...     out.npy(Path("support.npy"), support)
>>> out.written                                                # doctest: +SKIP
[PosixPath('axis.json'), PosixPath('support.npy')]
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import signal
import stat
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .command import BadInput

# Read-back of a written mesh costs about as much as writing it: only below this size.
MESH_READ_BACK_BYTES = 64 * 2**20


@dataclass(frozen=True)
class Output:
    """One requested output: the option that named it, its path and allowed extensions.

    Attributes
    ----------
    option : str
        The command-line option (``"--json"``), used in messages.
    path : Path or None
        None when the option was not given.
    suffixes : tuple of str
        Allowed extensions, lower case with the dot (``(".json",)``).
    """

    option: str
    path: Path | None
    suffixes: tuple


def _real(path):
    return Path(os.path.realpath(path))


def _same_file(a, b):
    """True if `a` and `b` name one file (also through links) or one path."""
    if _real(a) == _real(b):
        return True
    with contextlib.suppress(OSError):
        return os.path.samefile(a, b)
    return False


def check_outputs(outputs, inputs=(), *, overwrite_input=False):
    """Check output paths before any work; raise `BadInput` naming the first problem.

    Parameters
    ----------
    outputs : iterable of Output
        Outputs whose `path` is None are skipped.
    inputs : iterable of (str, Path)
        (what, path) of the input files, e.g. ``[("mesh", Path("pot.ply"))]``.
    overwrite_input : bool
        Allow an output to replace an input (``--force-overwrite-input``).

    Raises
    ------
    BadInput
        One line: ``"--out x/pot.ply: the folder x does not exist"``.
    """
    inputs = [(what, Path(path)) for what, path in inputs if path is not None]
    seen = []
    for out in outputs:
        if out.path is None:
            continue
        path = Path(out.path)
        where = f"{out.option} {path}"
        if path.suffix.lower() not in out.suffixes:
            raise BadInput(f"{where}: unsupported extension {path.suffix or '(none)'!r} "
                           f"(use {' or '.join(out.suffixes)})")
        real = _real(path)
        if real.exists():
            mode = real.stat().st_mode
            if stat.S_ISDIR(mode):
                raise BadInput(f"{where}: is a folder, not a file")
            if not stat.S_ISREG(mode):
                raise BadInput(f"{where}: exists and is not a regular file (a device, pipe "
                               "or socket); give a file path")
        folder = real.parent
        if not folder.exists():
            raise BadInput(f"{where}: the folder {path.parent} does not exist")
        if not folder.is_dir():
            raise BadInput(f"{where}: {path.parent} is not a folder")
        _probe_writable(folder, where, path.parent)
        for what, source in inputs:
            if _same_file(path, source) and not overwrite_input:
                raise BadInput(f"{where}: is the input {what} {source}; writing there would "
                               "replace the scan (give another path, or "
                               "--force-overwrite-input)")
        for option, other in seen:
            if _same_file(path, other):
                raise BadInput(f"{where}: the same file as {option}; give each output "
                               "its own path")
        seen.append((out.option, path))


def _probe_writable(folder, where, shown):
    # os.access is wrong for root and for read-only mounts: try to create a file.
    try:
        fd, probe = tempfile.mkstemp(dir=folder, prefix=".axisym-probe-")
    except OSError as err:
        raise BadInput(f"{where}: cannot write in the folder {shown or '.'} "
                       f"({err.strerror or err})") from None
    os.close(fd)
    with contextlib.suppress(OSError):
        os.unlink(probe)


def _file_mode(target):
    """Mode bits for a new file: those of the file it replaces, else 0o666 less the umask."""
    with contextlib.suppress(OSError):
        return stat.S_IMODE(os.stat(target).st_mode)
    umask = os.umask(0)
    os.umask(umask)
    return 0o666 & ~umask


def _fsync_path(path):
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _fsync_folder(folder):
    with contextlib.suppress(OSError):  # not every file system lets a folder be synced
        fd = os.open(folder, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)


class OutputSet:
    """Files staged in temporary files and renamed over their targets together.

    Use as a context manager: leaving it normally commits every staged file;
    leaving it by an exception (or interrupt) removes them all. `written`
    lists the targets that were replaced.
    """

    def __init__(self):
        self._staged = []  # (temporary path, real target, path as given)
        self.written = []

    def __enter__(self):
        return self

    def __exit__(self, kind, error, tb):
        if kind is None:
            self.commit()
        else:
            self.discard()
        return False

    def stage(self, path, write, check=None):
        """Write one file through `write(temporary_path)`; keep it until `commit`.

        Parameters
        ----------
        path : Path
            The target. Symbolic links are followed: the file they point to is replaced.
        write : callable
            ``write(tmp)`` writes the whole file at `tmp` (same folder and
            extension as the target).
        check : callable, optional
            ``check(tmp)`` raises `ValueError` if what was written is wrong.

        Raises
        ------
        BadInput
            The file could not be written (disk full, permissions...) or failed
            its check; nothing is left behind.
        """
        path = Path(path)
        target = _real(path)
        fd, tmp = tempfile.mkstemp(dir=target.parent, prefix=f".{target.name}.",
                                   suffix=f".tmp{target.suffix}")
        os.close(fd)
        tmp = Path(tmp)
        self._staged.append((tmp, target, path))
        try:
            write(tmp)
            _fsync_path(tmp)
            if tmp.stat().st_size == 0:
                raise ValueError("the written file is empty")
            if check is not None:
                check(tmp)
            os.chmod(tmp, _file_mode(target))
        except (OSError, ValueError) as err:
            self.discard()
            detail = err.strerror if isinstance(err, OSError) and err.strerror else err
            raise BadInput(f"{path}: could not be written ({detail}); "
                           "no output file was changed") from None
        return path

    def text(self, path, text):
        """Stage a UTF-8 text file."""
        return self.stage(path, lambda tmp: _write_bytes(tmp, text.encode("utf-8")))

    def bytes(self, path, data):
        """Stage a file of raw bytes (PNG, CSV, HTML, ...)."""
        return self.stage(path, lambda tmp: _write_bytes(tmp, bytes(data)))

    def json(self, path, doc):
        """Stage a JSON document (indented, newline-terminated); read back to check it."""
        text = json_text(doc)

        def check(tmp):
            json.loads(tmp.read_text(encoding="utf-8"))

        return self.stage(path, lambda tmp: _write_bytes(tmp, text.encode("utf-8")), check)

    def npy(self, path, array):
        """Stage a NumPy ``.npy`` array; read back to check shape and values."""
        array = np.asarray(array)
        buffer = io.BytesIO()
        np.save(buffer, array, allow_pickle=False)

        def check(tmp):
            back = np.load(tmp, allow_pickle=False)
            if back.shape != array.shape or not np.array_equal(back, array, equal_nan=True):
                raise ValueError("read-back differs from the array")

        return self.stage(path, lambda tmp: _write_bytes(tmp, buffer.getvalue()), check)

    def mesh(self, path, V, F):
        """Stage a triangle mesh (format from the extension); read back to check counts."""
        from .meshio import check_written_mesh, write_mesh_file

        return self.stage(path, lambda tmp: write_mesh_file(tmp, V, F),
                          lambda tmp: check_written_mesh(tmp, V, F))

    def commit(self):
        """Rename every staged file over its target.

        Ctrl+C and SIGTERM wait until all are renamed: a run's outputs appear together.
        """
        folders = set()
        mask = getattr(signal, "pthread_sigmask", None)  # not on Windows
        previous = mask(signal.SIG_BLOCK, {signal.SIGINT, signal.SIGTERM}) if mask else None
        try:
            for tmp, target, path in self._staged:
                os.replace(tmp, target)
                folders.add(target.parent)
                self.written.append(path)
            self._staged.clear()
        finally:
            if mask:
                mask(signal.SIG_SETMASK, previous)
        for folder in folders:
            _fsync_folder(folder)

    def discard(self):
        """Remove every staged temporary file; no target is touched."""
        for tmp, _, _ in self._staged:
            with contextlib.suppress(OSError):
                os.unlink(tmp)
        self._staged.clear()


def json_text(doc):
    """`doc` as indented, newline-terminated strict JSON (NaN and infinities as null)."""
    return json.dumps(_json_safe(doc), indent=2, allow_nan=False) + "\n"


def _json_safe(value):
    """`value` with NaN and infinities as null: strict JSON has no such numbers."""
    if isinstance(value, dict):
        return {key: _json_safe(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [_json_safe(item) for item in value]
    if isinstance(value, float) and not np.isfinite(value):
        return None
    if isinstance(value, np.generic):
        return _json_safe(value.item())
    return value


def _write_bytes(path, data):
    with open(path, "wb") as handle:
        handle.write(data)


def _write_one(kind, path, value):
    """Write one file through the `OutputSet` method named `kind`."""
    with OutputSet() as out:
        getattr(out, kind)(path, value)


def write_text(path, text):
    """Write a text file atomically (see `OutputSet`)."""
    _write_one("text", path, text)


def write_bytes(path, data):
    """Write raw bytes atomically."""
    _write_one("bytes", path, data)


def write_json(path, doc):
    """Write a JSON document atomically."""
    _write_one("json", path, doc)


def write_npy(path, array):
    """Write a ``.npy`` array atomically."""
    _write_one("npy", path, array)
