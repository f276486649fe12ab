"""Reading and writing triangle meshes: PLY, OBJ, OFF, STL, glTF/GLB.

Reading never crashes the process and never scrambles data: PLY goes through
plyfile (pure Python) after a checked pre-pass of its header, OBJ, OFF and STL
through the small NumPy parsers here, glTF/GLB through trimesh (both
libraries are imported only when such a file is read, so `core` imports
without them). Polygons are triangulated as fans and counted in the notes;
lying headers, truncation and bad indices raise `ValueError` with one line
that says what is wrong. Writing goes through `core.outputs` (temporary file,
fsync, read-back, rename): a failed write leaves no file and raises.

Only the command line and the benchmarks read files: Blender reads meshes itself.
"""

from __future__ import annotations

import re
import struct
import warnings
from pathlib import Path

import numpy as np

READABLE = (".ply", ".obj", ".off", ".stl", ".glb", ".gltf")
WRITABLE = (".ply", ".obj", ".off", ".stl")
# Beyond this an index is not a vertex number but garbage (a lying header, bad bytes).
MAX_INDEX = 2**40


def read_mesh(path, notes=None):
    """Read a triangle mesh.

    Parameters
    ----------
    path : str or Path
        A PLY (ASCII or binary, either byte order), OBJ, OFF, STL (ASCII or
        binary), glTF or GLB file.
    notes : list, optional
        If given, what the reader changed is appended to it in words
        ("triangulated 120 quads and larger polygons into 240 triangles").

    Returns
    -------
    V : (n, 3) float
    F : (m, 3) int64
        Empty (0, 3) for a point cloud.

    Raises
    ------
    ValueError
        One line naming the file and the problem: missing, of another format,
        truncated, a header that lies, indices out of range, no vertices.
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in READABLE:
        raise ValueError(f"{path.name}: unsupported format {suffix or '(no extension)'!r} "
                         f"(use one of {', '.join(READABLE)})")
    if not path.exists():
        raise ValueError(f"{path}: no such file")
    if not path.is_file():
        raise ValueError(f"{path}: not a file")
    if path.stat().st_size == 0:
        raise ValueError(f"{path.name}: the file is empty")
    found = []
    reader = {".ply": _read_ply, ".obj": _read_obj, ".off": _read_off, ".stl": _read_stl,
              ".glb": _read_gltf, ".gltf": _read_gltf}[suffix]
    try:
        V, polygons = reader(path, found)
    except MeshFileError as err:
        raise ValueError(f"{path.name}: {err}") from None
    except MemoryError:
        raise ValueError(f"{path.name}: too large to read into memory") from None
    V = np.asarray(V, dtype=float).reshape(-1, 3)
    if len(V) == 0:
        raise ValueError(f"{path.name}: the file holds no vertices")
    F = _triangulate(polygons, len(V), found, path.name)
    if notes is not None:
        notes.extend(found)
    return V, F


class MeshFileError(ValueError):
    """A file that does not hold what its format says (raised without the file name)."""


def _triangulate(polygons, n_vertices, notes, name):
    """(m, 3) int64 triangles, in the file's face order, fans for polygons of d > 3 sides.

    `polygons` is a list of (rows, block): `block` (k, d) indices of k faces
    of d sides, `rows` (k,) their positions among all faces (None: in order).
    """
    triangles, sources = [], []
    n_polygons = n_made = 0
    for rows, block in polygons:
        block = np.asarray(block)
        if block.size == 0:
            continue
        if block.ndim != 2 or block.shape[1] < 3:
            raise ValueError(f"{name}: a face with fewer than 3 vertices")
        if not np.issubdtype(block.dtype, np.integer):
            raise ValueError(f"{name}: face indices are not whole numbers")
        block = block.astype(np.int64)
        low, high = int(block.min()), int(block.max())
        if low < 0 or high >= n_vertices:
            bad = low if low < 0 else high
            raise ValueError(f"{name}: face index {bad} out of range for {n_vertices} vertices")
        d = block.shape[1]
        fans = [block[:, [0, j, j + 1]] for j in range(1, d - 1)]
        triangles.append(np.stack(fans, axis=1).reshape(-1, 3))
        rows = np.arange(len(block)) if rows is None else np.asarray(rows)
        sources.append(np.repeat(rows, d - 2))
        if d > 3:
            n_polygons += len(block)
            n_made += len(block) * (d - 2)
    if n_polygons:
        notes.append(f"triangulated {n_polygons} polygons of 4 or more sides into "
                     f"{n_made} triangles")
    if not triangles:
        return np.zeros((0, 3), dtype=np.int64)
    F = np.concatenate(triangles)
    if len(triangles) > 1:  # several polygon sizes: back to the file's order
        F = F[np.argsort(np.concatenate(sources), kind="stable")]
    return F


def _group_by_length(faces):
    """Python lists of indices -> [(rows, (k, d) int64 array)], one per polygon size."""
    if not faces:
        return []
    lengths = np.fromiter((len(f) for f in faces), dtype=np.int64, count=len(faces))
    if lengths.min() < 3:
        row = int(np.flatnonzero(lengths < 3)[0])
        raise MeshFileError(f"face {row} has {int(lengths[row])} vertices (3 or more needed)")
    blocks = []
    for d in np.unique(lengths):
        rows = np.flatnonzero(lengths == d)
        block = np.array([faces[i] for i in rows], dtype=np.int64).reshape(-1, int(d))
        blocks.append((rows, block))
    return blocks


def _finite(V):
    V = np.asarray(V, dtype=float)
    bad = ~np.isfinite(V).all(axis=1) if V.ndim == 2 and len(V) else np.zeros(0, bool)
    if bad.any():
        raise MeshFileError(f"{int(bad.sum())} vertices have NaN or infinite coordinates "
                            f"(first: vertex {int(np.flatnonzero(bad)[0])})")
    return V


# ------------------------------------------------------------------------------- PLY

_PLY_TYPES = {"char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1",
              "short": "i2", "int16": "i2", "ushort": "u2", "uint16": "u2",
              "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
              "float": "f4", "float32": "f4", "double": "f8", "float64": "f8"}
_HEADER_LIMIT = 1 << 20


def _ply_header(raw):
    """(format, elements, header length) from the start of a PLY file.

    Elements are (name, count, properties); a property is (name, type) or
    (name, (count type, item type)) for a list. Checked here, before plyfile
    sees the file, so that nothing can ask it for absurd allocations.
    """
    if not raw.startswith(b"ply"):
        raise MeshFileError("not a PLY file (it does not start with 'ply')")
    end = re.search(rb"end_header[ \t]*\r?\n", raw)
    if end is None:
        raise MeshFileError("truncated or damaged header (no 'end_header' line)")
    try:
        lines = raw[:end.start()].decode("ascii").splitlines()
    except UnicodeDecodeError:
        raise MeshFileError("the header holds non-text bytes") from None
    fmt, elements = None, []
    for number, line in enumerate(lines[1:], start=2):
        words = line.split()
        if not words or words[0] in ("comment", "obj_info"):
            continue
        try:
            if words[0] == "format":
                fmt = words[1]
                if fmt not in ("ascii", "binary_little_endian", "binary_big_endian"):
                    raise MeshFileError(f"unknown format {fmt!r}")
            elif words[0] == "element":
                count = int(words[2])
                if count < 0:
                    raise MeshFileError(f"element {words[1]!r} announces {count} items")
                elements.append((words[1], count, []))
            elif words[0] == "property":
                if not elements:
                    raise MeshFileError(f"header line {number}: a property before any element")
                if words[1] == "list":
                    kind = (_PLY_TYPES[words[2]], _PLY_TYPES[words[3]])
                    if kind[0][0] == "f":
                        raise MeshFileError(f"header line {number}: a list counted by floats")
                    elements[-1][2].append((words[4], kind))
                else:
                    elements[-1][2].append((words[2], _PLY_TYPES[words[1]]))
            else:
                raise MeshFileError(f"header line {number}: unknown keyword {words[0]!r}")
        except (IndexError, KeyError, ValueError) as err:
            if isinstance(err, MeshFileError):
                raise
            raise MeshFileError(f"header line {number} is damaged: {line.strip()[:60]!r}") from None
    if fmt is None:
        raise MeshFileError("the header has no 'format' line")
    return fmt, elements, end.end()


def _ply_min_bytes(fmt, properties):
    """The fewest bytes (binary) or characters (ASCII) one item of an element can take."""
    if fmt == "ascii":
        return 2 * len(properties)  # a digit and a separator each
    return sum(np.dtype(kind[0] if isinstance(kind, tuple) else kind).itemsize
               for _, kind in properties)


def _plural(word, count):
    return word if count == 1 else ("vertices" if word == "vertex" else word + "s")


def _read_ply(path, notes):
    size = path.stat().st_size
    with open(path, "rb") as handle:
        fmt, elements, start = _ply_header(handle.read(_HEADER_LIMIT))
    _ply_check_sizes(fmt, elements, size - start)
    face_list = _ply_face_list(elements)
    V, polygons, end = _ply_read_data(path, fmt, elements, start, face_list)
    if end is not None and size > end:
        notes.append(f"ignored {size - end} bytes after the last element")
    return V, polygons


def _ply_check_sizes(fmt, elements, room):
    """Raise unless the `room` bytes after the header can hold what the header announces."""
    if "vertex" not in [name for name, _, _ in elements]:
        raise MeshFileError("no 'vertex' element in the header")
    need = 0
    for i, (name, count, properties) in enumerate(elements):
        per = _ply_min_bytes(fmt, properties)
        need += count * per
        if need > room:
            if i == 0:
                raise MeshFileError(
                    f"truncated or lying header: {count} {_plural(name, count)} announced, "
                    f"but the {room} bytes after the header hold at most {room // max(per, 1)}")
            announced = ", ".join(f"{c} {_plural(n, c)}" for n, c, _ in elements[:i + 1])
            raise MeshFileError(f"truncated or lying header: {announced} announced need at "
                                f"least {need} bytes, but {room} follow the header")


def _ply_face_list(elements):
    """The name of the faces' index list (None without faces); raise if a part is missing."""
    properties = {name: props for name, _, props in elements}
    missing = [axis for axis in "xyz" if axis not in dict(properties["vertex"])]
    if missing:
        raise MeshFileError(f"the vertices have no {', '.join(missing)} coordinate")
    if "face" not in properties:
        return None
    face_list = None
    for prop, kind in properties["face"]:
        if isinstance(kind, tuple) and prop in ("vertex_indices", "vertex_index"):
            face_list = prop
    if face_list is None:
        raise MeshFileError("the faces have no 'vertex_indices' list")
    return face_list


def _ply_read_data(path, fmt, elements, start, face_list):
    """(V (n, 3) float, polygons, end offset or None for ASCII) of a checked PLY file.

    Triangles are read as fixed-length lists first (fast); mixed polygons go
    to the direct binary reader where the layout allows, else to plyfile's
    general reader. plyfile's errors become one-line `MeshFileError`s.
    """
    import plyfile

    def load(known):
        with open(path, "rb") as handle:
            data = plyfile.PlyData.read(handle, mmap=True, known_list_len=known)
            # (an ASCII read wraps and closes the handle: no position to ask)
            return data, None if fmt == "ascii" else handle.tell()

    faces = {name: props for name, _, props in elements}.get("face", [])
    fast = {"face": {prop: 3 for prop, kind in faces if isinstance(kind, tuple)}} \
        if face_list else {}
    try:
        try:
            data, end = load(fast)
        except plyfile.PlyElementParseError as err:
            if not fast or err.element is None or err.element.name != "face":
                raise
            # Mixed polygons (or damaged faces). plyfile's row-by-row reader takes about
            # 14 s per million faces: a direct read where the layout allows.
            direct = _ply_binary_polygons(path, fmt, elements, start, face_list)
            if direct is not None:
                V, polygons, end = direct
                return _finite(V), polygons, end
            data, end = load({})
    except plyfile.PlyElementParseError as err:
        count = err.element.count if err.element is not None else 0
        name = err.element.name if err.element is not None else "data"
        if err.message == "early end-of-file":
            raise MeshFileError(f"truncated: {count} {_plural(name, count)} announced, "
                                f"{err.row} read") from None
        where = f" ({name} {err.row})" if err.row is not None else ""
        raise MeshFileError(f"damaged data{where}: {err.message}") from None
    except plyfile.PlyParseError as err:
        raise MeshFileError(f"damaged file: {err}") from None
    except (ValueError, OverflowError, TypeError) as err:
        raise MeshFileError(f"damaged data: {err}") from None
    return (*_ply_arrays(data, face_list), end)


def _ply_arrays(data, face_list):
    """(V (n, 3) float, polygons) from what plyfile read."""
    vertices = data["vertex"].data
    V = _finite(np.column_stack([vertices[axis].astype(float) for axis in "xyz"])
                if len(vertices) else np.zeros((0, 3)))
    if face_list is None:
        return V, []
    column = data["face"].data[face_list]
    if len(column) == 0:
        return V, []
    if column.dtype != object:  # the fixed-length (mmap) read: (m, 3)
        return V, [(None, np.asarray(column).reshape(len(column), -1))]
    return V, _group_by_length([list(f) for f in column])


def _ply_binary_polygons(path, fmt, elements, start, face_list):
    """(V, polygons, end) of a binary PLY whose faces have one list property, else None.

    For files of polygons of several sizes: the elements before the faces must
    have fixed-size items, the faces only their index list, and nothing may
    follow them (otherwise plyfile's general reader is used).
    """
    names = [name for name, _, _ in elements]
    i_face = names.index("face")
    face_props = elements[i_face][2]
    if fmt == "ascii" or i_face != len(elements) - 1 or len(face_props) != 1:
        return None
    if any(isinstance(kind, tuple) for _, _, props in elements[:i_face] for _, kind in props):
        return None
    order = "<" if fmt == "binary_little_endian" else ">"
    raw = np.fromfile(path, dtype=np.uint8)
    offset, V = start, None
    for name, count, props in elements[:i_face]:
        dtype = np.dtype([(prop, order + kind) for prop, kind in props])
        if name == "vertex":
            items = np.frombuffer(raw, dtype=dtype, count=count, offset=offset)
            V = np.column_stack([items[axis].astype(float) for axis in "xyz"])
        offset += count * dtype.itemsize
    count_type, index_type = face_props[0][1]
    count_dtype = np.dtype(order + count_type)
    index_dtype = np.dtype(order + index_type)
    n_faces = elements[i_face][1]
    starts = np.empty(n_faces, dtype=np.int64)
    sizes = np.empty(n_faces, dtype=np.int64)
    step, width, total = count_dtype.itemsize, index_dtype.itemsize, len(raw)
    data = raw.tobytes() if step == 1 else None
    pos = offset
    for row in range(n_faces):  # each face's position follows from the sizes before it
        if pos + step > total:
            raise MeshFileError(f"truncated: {n_faces} faces announced, {row} read")
        k = data[pos] if step == 1 else int(raw[pos:pos + step].view(count_dtype)[0])
        starts[row], sizes[row] = pos + step, k
        pos += step + k * width
        if pos > total:
            raise MeshFileError(f"truncated: {n_faces} faces announced, {row} read")
    if n_faces and sizes.min() < 3:
        row = int(np.flatnonzero(sizes < 3)[0])
        raise MeshFileError(f"face {row} has {int(sizes[row])} vertices (3 or more needed)")
    polygons = []
    for k in np.unique(sizes):
        rows = np.flatnonzero(sizes == k)
        columns = [raw[(starts[rows] + j * width)[:, None] + np.arange(width)]
                   .copy().view(index_dtype).ravel() for j in range(int(k))]
        polygons.append((rows, np.column_stack(columns).astype(np.int64)))
    return V, polygons, pos


# ------------------------------------------------------------------------------- OBJ

_OBJ_KEYWORD = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")


_OBJ_INDEX = r"[1-9][0-9]{0,17}"
_OBJ_TRIANGLES = re.compile(rf"(?:{_OBJ_INDEX}[ \t]+{_OBJ_INDEX}[ \t]+{_OBJ_INDEX}[ \t\r]*\n)*")
_THREE_WORDS = re.compile(r"(?:\S+[ \t]+\S+[ \t]+\S+[ \t\r]*\n)*")
# A line that is neither blank, a comment nor a statement (keyword, then space or end).
_OBJ_ODD_LINE = re.compile(r"^[ \t]*(?![#\r\n]|$|[A-Za-z_][A-Za-z0-9_]*(?:[ \t\r]|$))",
                           re.MULTILINE)


def _obj_quick(text):
    """(V, polygons) for the common OBJ: "v x y z" and "f i j k" with positive indices.

    Checked by patterns, parsed in one NumPy call per block; anything else (slashes,
    relative indices, polygons, damage) returns None for the line-by-line reader.
    """
    if _OBJ_ODD_LINE.search(text):
        return None
    vertex_text = "\n".join(re.findall(r"^[ \t]*v[ \t]+([^\n]*)", text, re.MULTILINE)) + "\n"
    face_text = "\n".join(re.findall(r"^[ \t]*f[ \t]+([^\n]*)", text, re.MULTILINE)) + "\n"
    if not (_THREE_WORDS.fullmatch(vertex_text.lstrip("\n"))
            and _OBJ_TRIANGLES.fullmatch(face_text.lstrip("\n"))):
        return None
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # numpy warns (and stops) at unreadable text
        try:
            V = np.fromstring(vertex_text, sep=" ").reshape(-1, 3)
            F = np.fromstring(face_text, sep=" ", dtype=np.int64).reshape(-1, 3) - 1
        except (ValueError, DeprecationWarning):
            return None
    if len(V) == 0 or (len(F) and F.max() >= len(V)):
        return None
    return _finite(V), [(None, F)]


def _read_obj(path, notes):
    text = _text(path)
    quick = _obj_quick(text)
    if quick is not None:
        return quick
    coords, coord_lines = [], []
    faces, face_lines, seen = [], [], []  # index words, line numbers, vertices before
    for number, line in enumerate(text.splitlines(), start=1):
        words = line.split()
        if not words or words[0].startswith("#"):
            continue
        key = words[0]
        if key == "v":
            coords.append(words[1:4])
            coord_lines.append(number)
        elif key == "f":
            # v, v/vt, v//vn or v/vt/vn: the vertex index comes first.
            faces.append([w.split("/", 1)[0] for w in words[1:]] if "/" in line else words[1:])
            face_lines.append(number)
            seen.append(len(coords))
        elif not _OBJ_KEYWORD.match(key):  # (texture, normals, groups... are skipped)
            raise MeshFileError(f"line {number}: not OBJ (starts with {key[:16]!r})")
    if not coords and not faces:
        raise MeshFileError("no vertices or faces: not an OBJ mesh")
    V = _number_rows(coords, float, coord_lines, 3, "a vertex with fewer than 3 coordinates")
    lengths = np.fromiter(map(len, faces), dtype=np.int64, count=len(faces))
    if len(faces) and lengths.min() < 3:
        row = int(np.flatnonzero(lengths < 3)[0])
        raise MeshFileError(f"line {face_lines[row]}: a face with {int(lengths[row])} vertices "
                            "(3 or more needed)")
    seen = np.asarray(seen, dtype=np.int64)
    polygons = []
    for d in np.unique(lengths):
        rows = np.flatnonzero(lengths == d)
        index = _number_rows([faces[i] for i in rows], np.int64,
                             [face_lines[i] for i in rows], int(d), "")
        # OBJ counts from 1; negative indices count back from the latest vertex.
        resolved = np.where(index > 0, index - 1, seen[rows][:, None] + index)
        bad = (index == 0) | (resolved < 0) | (resolved >= len(V))
        if bad.any():
            r, c = np.argwhere(bad)[0]
            raise MeshFileError(f"line {face_lines[rows[r]]}: face index "
                                f"{faces[rows[r]][c][:24]} out of range for {len(V)} vertices")
        polygons.append((rows, resolved))
    return _finite(V), polygons


def _number_rows(rows, dtype, line_numbers, width, short_message, *, where="line"):
    """Rows of number words -> (len(rows), width) array, converted in one NumPy call.

    On a problem the rows are scanned one by one to say where it is.
    """
    if not rows:
        return np.zeros((0, width), dtype=dtype)
    if any(len(row) != width for row in rows):
        row = next(i for i, r in enumerate(rows) if len(r) != width)
        raise MeshFileError(f"{where} {line_numbers[row]}: {short_message}")
    try:
        return np.array(rows, dtype=dtype)
    except (ValueError, OverflowError):
        pass
    kind = "whole number" if dtype is np.int64 else "number"
    for row, number in zip(rows, line_numbers, strict=True):
        for word in row:
            try:
                value = int(word) if dtype is np.int64 else float(word)
            except ValueError:
                raise MeshFileError(f"{where} {number}: {word[:24]!r} is not a {kind}") from None
            if dtype is np.int64 and abs(value) >= 2**62:
                raise MeshFileError(f"{where} {number}: index {word[:24]} out of range")
    raise MeshFileError(f"{where} {line_numbers[0]}: numbers that could not be read")


def _text(path):
    raw = path.read_bytes()
    if b"\0" in raw[:65536]:
        raise MeshFileError("binary data where text was expected")
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError:
        return raw.decode("latin-1")


# ------------------------------------------------------------------------------- OFF

def _read_off(path, notes):
    # Comments and blank lines aside, OFF is a stream of numbers after its counts.
    lines = [line.split("#", 1)[0].strip() for line in _text(path).splitlines()]
    lines = [line for line in lines if line]
    keyword = re.match(r"(ST)?C?N?4?OFF", lines[0]) if lines else None
    if keyword is None:
        raise MeshFileError("not an OFF file (no 'OFF' at its start)")
    if "4" in keyword.group():
        raise MeshFileError("4-dimensional OFF is not a surface in space")
    head = lines[0][keyword.end():].split()
    rest = lines[1:]
    if not head:
        if not rest:
            raise MeshFileError("truncated: no vertex and face counts")
        head, rest = rest[0].split(), rest[1:]
    try:
        n_vertices, n_faces = int(head[0]), int(head[1])
    except (IndexError, ValueError):
        raise MeshFileError("damaged counts line (expected: vertices faces edges)") from None
    if n_vertices < 0 or n_faces < 0:
        raise MeshFileError(f"negative counts ({n_vertices} vertices, {n_faces} faces)")
    if len(rest) < n_vertices:
        raise MeshFileError(f"truncated: {n_vertices} vertices announced, {len(rest)} read")
    face_lines = rest[n_vertices:n_vertices + n_faces]
    if len(face_lines) < n_faces:
        raise MeshFileError(f"truncated: {n_faces} faces announced, {len(face_lines)} read")
    quick = _off_quick(rest[:n_vertices], face_lines)
    if quick is not None:
        return quick
    vertex_rows = [line.split()[:3] for line in rest[:n_vertices]]
    V = _number_rows(vertex_rows, float, range(n_vertices), 3,
                     "fewer than 3 coordinates", where="vertex")
    words = [line.split() for line in face_lines]
    counts = _number_rows([w[:1] for w in words], np.int64, range(n_faces), 1, "",
                          where="face").ravel()
    polygons = []
    for k in np.unique(counts):
        rows = np.flatnonzero(counts == k)
        if k < 3:
            raise MeshFileError(f"face {rows[0]} has {k} vertices (3 or more needed)")
        # Colour values may follow the k indices on a face line.
        index_rows = [words[i][1:1 + k] for i in rows]
        short = next((i for i, r in zip(rows, index_rows, strict=True) if len(r) < k), None)
        if short is not None:
            raise MeshFileError(f"face {short} announces {k} vertices and lists "
                                f"{len(words[short]) - 1}")
        polygons.append((rows, _number_rows(index_rows, np.int64, rows, int(k), "",
                                            where="face")))
    return _finite(V), polygons


_OFF_VERTEX_LINES = re.compile(r"(?:\S+[ \t]+\S+[ \t]+\S+\n)*")
_OFF_FACE_LINES = re.compile(r"(?:3[ \t]+\S+[ \t]+\S+[ \t]+\S+\n)*")


def _off_quick(vertex_lines, face_lines):
    """(V, polygons) when every vertex line is x y z and every face a bare triangle, else None.

    The common case, parsed in one NumPy call per block; anything else (colours,
    polygons, damage) goes through the line-by-line reader, which says what is wrong.
    """
    vertex_text = "\n".join(vertex_lines) + "\n"
    face_text = "\n".join(face_lines) + "\n"
    # Three words on each vertex line, "3" and three words on each face line: checked
    # first, so that a line with a word too many and one with a word too few cannot
    # shift every number after them.
    if not (_OFF_VERTEX_LINES.fullmatch(vertex_text) and _OFF_FACE_LINES.fullmatch(face_text)):
        return None
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # numpy warns (and stops) at unreadable text
        try:
            V = np.fromstring(vertex_text, sep=" ")
            F = np.fromstring(face_text, sep=" ", dtype=np.int64)
        except (ValueError, DeprecationWarning):
            return None
    if V.size != 3 * len(vertex_lines) or F.size != 4 * len(face_lines):
        return None
    F = F.reshape(-1, 4)
    if len(F) and not (F[:, 0] == 3).all():
        return None
    return _finite(V.reshape(-1, 3)), [(None, F[:, 1:])]


# ------------------------------------------------------------------------------- STL

_STL_RECORD = np.dtype([("normal", "<f4", 3), ("corners", "<f4", (3, 3)), ("attr", "<u2")])


def _read_stl(path, notes):
    raw = path.read_bytes()
    if len(raw) >= 84:
        (count,) = struct.unpack("<I", raw[80:84])
        if 84 + count * 50 == len(raw):
            triangles = np.frombuffer(raw, dtype=_STL_RECORD, count=count, offset=84)
            return _stl_soup(triangles["corners"], notes)
    head = raw[:5].lower()
    if head != b"solid" or b"\0" in raw[:65536]:
        if len(raw) >= 84:
            (count,) = struct.unpack("<I", raw[80:84])
            read = (len(raw) - 84) // 50
            raise MeshFileError(f"truncated or damaged binary STL: {count} triangles "
                                f"announced, {min(read, count) if read < count else read} "
                                "found")
        raise MeshFileError("neither binary STL nor ASCII STL ('solid ...')")
    text = raw.decode("latin-1")
    numbers = re.findall(r"^\s*vertex\s+(\S+)\s+(\S+)\s+(\S+)", text, flags=re.MULTILINE)
    n_facets = len(re.findall(r"^\s*endfacet\b", text, flags=re.MULTILINE))
    n_started = len(re.findall(r"^\s*facet\b", text, flags=re.MULTILINE))
    if not re.search(r"^\s*endsolid\b", text, flags=re.MULTILINE):
        raise MeshFileError(f"truncated ASCII STL: no 'endsolid' line ({n_facets} complete "
                            f"facets of {n_started} begun)")
    try:
        corners = np.array(numbers, dtype=float).reshape(-1, 3)
    except ValueError:
        raise MeshFileError("an ASCII STL vertex with non-numbers") from None
    if len(corners) % 3 or len(corners) != 3 * n_facets:
        raise MeshFileError(f"truncated or damaged ASCII STL: {len(corners)} corners in "
                            f"{n_facets} complete facets")
    return _stl_soup(corners.reshape(-1, 3, 3), notes)


def _stl_soup(corners, notes):
    # STL keeps each triangle apart: the validator merges the shared corners.
    corners = _finite(np.asarray(corners, dtype=float).reshape(-1, 3))
    return corners, [(None, np.arange(len(corners), dtype=np.int64).reshape(-1, 3))]


# ------------------------------------------------------------------------------ glTF

def _read_gltf(path, notes):
    try:
        import trimesh
    except ImportError:
        raise MeshFileError("reading glTF/GLB needs the trimesh package "
                            "(pip install -r requirements.txt)") from None
    import logging

    # trimesh logs parse problems; the error raised below says them once.
    logger = logging.getLogger("trimesh")
    level = logger.level
    logger.setLevel(logging.CRITICAL)
    if path.suffix.lower() == ".gltf":
        _check_gltf_json(path)
    try:
        scene = trimesh.load_scene(str(path), process=False)
        meshes = _scene_meshes(scene, trimesh)
    except FileNotFoundError as err:
        missing = Path(str(err.filename or err)).name
        raise MeshFileError(f"a file it refers to is missing ({missing})") from None
    except (ValueError, KeyError, IndexError, TypeError, AttributeError, struct.error,
            OSError, UnicodeDecodeError, NotImplementedError) as err:
        raise MeshFileError(f"not a readable glTF/GLB mesh ({type(err).__name__}: "
                            f"{' '.join(str(err).split())[:120]})") from None
    finally:
        logger.setLevel(level)
    if not meshes:
        raise MeshFileError("the glTF/GLB scene holds no triangle mesh")
    V, polygons, offset = [], [], 0
    for mesh in meshes:
        vertices = np.asarray(mesh.vertices, dtype=float).reshape(-1, 3)
        faces = np.asarray(mesh.faces, dtype=np.int64).reshape(-1, 3)
        V.append(vertices)
        polygons.append((None, faces + offset))
        offset += len(vertices)
    if len(meshes) > 1:
        notes.append(f"joined the {len(meshes)} meshes of the glTF scene")
    return _finite(np.concatenate(V)), polygons


def _check_gltf_json(path):
    """A .gltf is a JSON object with an 'asset': say so plainly if it is not."""
    import json

    try:
        doc = json.loads(path.read_bytes().decode("utf-8"))
    except (UnicodeDecodeError, ValueError, RecursionError):
        raise MeshFileError("not a glTF file (not JSON text)") from None
    if not isinstance(doc, dict) or "asset" not in doc:
        raise MeshFileError("not a glTF file (no 'asset' in its JSON)")


def _scene_meshes(scene, trimesh):
    """The scene's triangle meshes, each moved by its node transform."""
    out = []
    for node in scene.graph.nodes_geometry:
        transform, name = scene.graph[node]
        geometry = scene.geometry.get(name)
        if isinstance(geometry, trimesh.Trimesh) and len(geometry.vertices):
            moved = geometry.copy()
            moved.apply_transform(transform)
            out.append(moved)
    return out


# ---------------------------------------------------------------------------- writing

def write_mesh(path, V, F):
    """Write a triangle mesh atomically; the format follows the file's extension.

    Parameters
    ----------
    path : str or Path
        A .ply (binary), .obj, .off or .stl (binary) file; its folder must exist.
    V : (n, 3) float
    F : (m, 3) int
        May be empty.

    Raises
    ------
    ValueError
        Unknown extension, or the file could not be written (then no file is
        left and an existing one is unchanged).
    """
    from .outputs import OutputSet

    path = Path(path)
    _check_writable_suffix(path)
    with OutputSet() as out:
        out.mesh(path, V, F)


def _check_writable_suffix(path):
    if path.suffix.lower() not in WRITABLE:
        raise ValueError(f"{path.name}: cannot write {path.suffix or 'that'} "
                         f"(use one of {', '.join(WRITABLE)})")


def _as_arrays(V, F):
    V = np.asarray(V, dtype=float).reshape(-1, 3)
    F = np.asarray(F, dtype=np.int64).reshape(-1, 3)
    if len(F) and (F.min() < 0 or F.max() >= len(V)):
        raise ValueError(f"face indices out of range for {len(V)} vertices")
    return V, F


def write_mesh_file(path, V, F):
    """Write a mesh straight to `path` (not atomic: `OutputSet.mesh` wraps this)."""
    path = Path(path)
    _check_writable_suffix(path)
    V, F = _as_arrays(V, F)
    suffix = path.suffix.lower()
    with open(path, "wb") as handle:
        if suffix == ".ply":
            handle.write((f"ply\nformat binary_little_endian 1.0\ncomment written by AxiSym\n"
                          f"element vertex {len(V)}\nproperty float x\nproperty float y\n"
                          f"property float z\nelement face {len(F)}\n"
                          "property list uchar int vertex_indices\nend_header\n").encode())
            handle.write(V.astype("<f4").tobytes())
            faces = np.zeros(len(F), dtype=[("n", "u1"), ("i", "<i4", 3)])
            faces["n"], faces["i"] = 3, F
            handle.write(faces.tobytes())
        elif suffix == ".obj":
            handle.write(f"# written by AxiSym: {len(V)} vertices, {len(F)} triangles\n".encode())
            np.savetxt(handle, V, fmt="v %.9g %.9g %.9g")
            np.savetxt(handle, F + 1, fmt="f %d %d %d")
        elif suffix == ".off":
            handle.write(f"OFF\n{len(V)} {len(F)} 0\n".encode())
            np.savetxt(handle, V, fmt="%.9g %.9g %.9g")
            np.savetxt(handle, F, fmt="3 %d %d %d")
        else:
            records = np.zeros(len(F), dtype=_STL_RECORD)
            corners = V[F]
            normals = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])
            length = np.linalg.norm(normals, axis=1, keepdims=True)
            with np.errstate(invalid="ignore", divide="ignore"):
                records["normal"] = np.where(length > 0, normals / length, 0)
            records["corners"] = corners
            handle.write(b"binary STL written by AxiSym".ljust(80, b" "))
            handle.write(struct.pack("<I", len(F)))
            handle.write(records.tobytes())


def check_written_mesh(path, V, F):
    """Read a just-written mesh back (when small enough) and compare its counts."""
    from .outputs import MESH_READ_BACK_BYTES

    path = Path(path)
    V, F = _as_arrays(V, F)
    if len(F) == 0 or path.stat().st_size > MESH_READ_BACK_BYTES:
        return
    try:
        back_V, back_F = read_mesh(path)
    except ValueError as err:
        raise ValueError(f"the written file does not read back ({err})") from None
    expected_V = 3 * len(F) if path.suffix.lower() == ".stl" else len(V)
    if len(back_F) != len(F) or len(back_V) != expected_V:
        raise ValueError(f"read back {len(back_V)} vertices and {len(back_F)} faces "
                         f"instead of {expected_V} and {len(F)}")
