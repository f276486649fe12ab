"""A corpus of awkward and broken files and arguments for the command line, with outcomes.

`make_corpus(folder)` writes every file into `folder` and returns the cases:
each is one class of bad (or merely unusual) input, the command to run in
`folder`, and the outcome the exit contract promises (code and words of the
one stderr line). `run_case` runs one in a forked child (a native crash
shows as a signal, not as a dead test session) and checks it: exit code,
one line on stderr, no traceback, inputs unchanged, no output written on
failure and no temporary file left, every claimed output present.

Run as a script, it runs every case and writes the table of classes and
outcomes to benchmarks/results/fuzz_classes.md::

    python tests/fuzz_corpus.py
"""

from __future__ import annotations

import faulthandler
import hashlib
import json
import os
import resource
import signal
import struct
import sys
import tempfile
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

# Imported here, once, so that every forked run starts with them loaded.
import core.cli  # noqa: E402
import core.detect  # noqa: E402
import core.profile_svg  # noqa: E402
import core.support  # noqa: E402
from core.command import EXIT_BAD_INPUT, EXIT_INTERRUPTED, EXIT_OK  # noqa: E402
from core.meshio import write_mesh  # noqa: E402
from devtools import synthetic  # noqa: E402

RESULTS = ROOT / "benchmarks" / "results" / "fuzz_classes.md"


@dataclass
class Case:
    """One class of input and the outcome promised for it.

    Attributes
    ----------
    name : str
        The class, in words (a row of the table).
    argv : list of str
        Arguments of ``python -m core``, paths relative to the corpus folder.
    code : int
        Expected exit status.
    words : str
        Expected in stderr's (last) line; "" for none.
    inputs : list of str
        Files that must be unchanged afterwards.
    outputs : list of str
        Files that must exist afterwards (all others in `out` must not).
    out : str
        The case's own output folder; on failure it must stay as it was.
    file_size_limit : int, optional
        RLIMIT_FSIZE for the run (a full disk, as the writer sees it).
    check : callable, optional
        ``check(folder, stdout, stderr)``: more assertions on a run that worked.
    analysis : bool
        The case runs a whole analysis (seconds, not milliseconds).
    """

    name: str
    argv: list
    code: int
    words: str = ""
    inputs: list = field(default_factory=list)
    outputs: list = field(default_factory=list)
    out: str = ""
    file_size_limit: int | None = None
    check: object = None
    analysis: bool = False


# ---------------------------------------------------------------------------- meshes

def quad_vase(n_rings=24, n_theta=40, arc=1.0):
    """A vase as a grid of quads about the z axis.

    Parameters
    ----------
    arc : float
        Fraction of the full turn kept (1: closed all round).

    Returns
    -------
    V : (n, 3) float
    Q : (m, 4) int
        Quads, consistently oriented.
    """
    z = np.linspace(0.0, 2.0, n_rings)
    r = 0.6 + 0.3 * np.sin(np.pi * z / 2.0) - 0.1 * z
    closed = arc >= 1.0
    n_cols = n_theta if closed else round(n_theta * arc) + 1
    theta = 2 * np.pi * np.arange(n_cols) / n_theta
    V = np.stack([np.outer(r, np.cos(theta)), np.outer(r, np.sin(theta)),
                  np.repeat(z[:, None], n_cols, axis=1)], axis=-1).reshape(-1, 3)
    grid = np.arange(n_rings * n_cols).reshape(n_rings, n_cols)
    right = np.roll(grid, -1, axis=1) if closed else grid[:, 1:]
    left = grid if closed else grid[:, :-1]
    Q = np.stack([left[:-1], right[:-1], right[1:], left[1:]], axis=-1).reshape(-1, 4)
    return V, Q


def ply_bytes(V, faces, *, fmt="binary_little_endian", vertex_count=None, face_count=None,
              colours=False):
    """A PLY file's bytes, with counts that may lie.

    Parameters
    ----------
    V : (n, 3) float
    faces : list of sequences of int
        Polygons of any size.
    fmt : {"ascii", "binary_little_endian", "binary_big_endian"}
    vertex_count, face_count : int, optional
        The counts the header announces (default: the true ones).
    colours : bool
        Add normals and RGB colours to the vertices.
    """
    n_v = len(V) if vertex_count is None else vertex_count
    n_f = len(faces) if face_count is None else face_count
    props = "property float x\nproperty float y\nproperty float z\n"
    if colours:
        props += ("property float nx\nproperty float ny\nproperty float nz\n"
                  "property uchar red\nproperty uchar green\nproperty uchar blue\n")
    head = (f"ply\nformat {fmt} 1.0\ncomment fuzz corpus\nelement vertex {n_v}\n{props}"
            f"element face {n_f}\nproperty list uchar int vertex_indices\nend_header\n")
    if fmt == "ascii":
        rows = []
        for x, y, z in V:
            extra = " 0 0 1 200 120 40" if colours else ""
            rows.append(f"{x:.7g} {y:.7g} {z:.7g}{extra}")
        rows += [" ".join(map(str, [len(f), *f])) for f in faces]
        return (head + "\n".join(rows) + "\n").encode()
    order = "<" if fmt == "binary_little_endian" else ">"
    if colours:
        vertex = np.zeros(len(V), dtype=[("p", f"{order}f4", 3), ("n", f"{order}f4", 3),
                                         ("c", "u1", 3)])
        vertex["p"], vertex["n"], vertex["c"] = V, (0, 0, 1), (200, 120, 40)
        body = vertex.tobytes()
    else:
        body = np.asarray(V, dtype=f"{order}f4").tobytes()
    body += b"".join(struct.pack(f"{order}B{len(f)}i", len(f), *map(int, f)) for f in faces)
    return head.encode() + body


def stl_bytes(V, F, ascii=False):
    """A binary or ASCII STL of the triangles."""
    corners = np.asarray(V, dtype=float)[np.asarray(F)]
    if ascii:
        lines = ["solid fuzz"]
        for tri in corners:
            lines += ["facet normal 0 0 0", " outer loop",
                      *[f"  vertex {x:.7g} {y:.7g} {z:.7g}" for x, y, z in tri],
                      " endloop", "endfacet"]
        return ("\n".join([*lines, "endsolid fuzz"]) + "\n").encode()
    records = np.zeros(len(F), dtype=[("n", "<f4", 3), ("c", "<f4", (3, 3)), ("a", "<u2")])
    records["c"] = corners
    return b"fuzz".ljust(80, b" ") + struct.pack("<I", len(F)) + records.tobytes()


def obj_text(V, faces, *, slashes=False):
    lines = [f"v {x:.9g} {y:.9g} {z:.9g}" for x, y, z in V]
    if slashes:
        lines += ["vt 0 0", "vn 0 0 1"]
        lines += ["f " + " ".join(f"{i + 1}/1/1" for i in f) for f in faces]
    else:
        lines += ["f " + " ".join(str(i + 1) for i in f) for f in faces]
    return "\n".join(lines) + "\n"


def glb_bytes(V, F):
    """A GLB of one triangle mesh (through trimesh's exporter)."""
    import trimesh

    return trimesh.Trimesh(V, F, process=False).export(file_type="glb")


# ---------------------------------------------------------------------------- corpus

def _write(folder, name, data):
    path = folder / name
    path.write_bytes(data if isinstance(data, bytes) else data.encode())
    return name


def _axis_z_check(folder, stdout, stderr, *, faces=None, note=None):
    doc = json.loads(stdout)
    direction = np.abs(np.array(doc["axis"]["direction"]))
    assert np.degrees(np.arccos(min(1.0, direction[2]))) < 2, doc["axis"]
    if faces is not None:
        assert doc["mesh"]["faces"] == faces, doc["mesh"]
    if note is not None:
        assert any(note in line for line in doc["notes"]), doc["notes"]


def make_corpus(folder):
    """Write the corpus into `folder`; return the list of `Case`."""
    folder = Path(folder)
    rng = np.random.default_rng(7)
    cases = []

    def out_folder():
        name = f"out{len(cases):03d}"
        (folder / name).mkdir()
        return name

    def add(name, argv, code, words="", *, inputs=(), outputs=(), **options):
        out = options.pop("out", None) or out_folder()
        argv = [a.replace("{out}", out) for a in argv]
        cases.append(Case(name, argv, code, words, list(inputs),
                          [o.replace("{out}", out) for o in outputs], out, **options))

    # Known good inputs: a partial quad vase about z, its triangles, and a broken pot.
    V, Q = quad_vase(arc=0.7)
    T = np.concatenate([Q[:, [0, 1, 2]], Q[:, [0, 2, 3]]])
    pot = synthetic.break_pot(synthetic.make_pot("vase", rng=rng, n_vertices=2500),
                              fragments=1, size=0.2, rng=rng)
    write_mesh(folder / "pot.ply", pot.V, pot.F)
    whole_V, whole_Q = quad_vase(arc=1.0)
    whole_T = np.concatenate([whole_Q[:, [0, 1, 2]], whole_Q[:, [0, 2, 3]]])
    write_mesh(folder / "intact.ply", whole_V, whole_T)
    _write(folder, "axis_z.json", json.dumps({"axis": {"direction": [0, 0, 1],
                                                       "point": [0, 0, 0]}}))
    good = ply_bytes(V, T)
    _write(folder, "tris.ply", good)

    # -- files that are fine, if unusual: read, triangulated, reported
    mixed_faces = []
    for i, quad in enumerate(Q):  # every third quad kept whole
        mixed_faces += [list(quad)] if i % 3 == 0 else [list(quad[[0, 1, 2]]),
                                                         list(quad[[0, 2, 3]])]
    n_quads = len(range(0, len(Q), 3))
    _write(folder, "mixed.ply", ply_bytes(V, mixed_faces))
    add("PLY of triangles with quads among them (scan export)",
        ["detect", "mixed.ply", "--quiet"], EXIT_OK, inputs=["mixed.ply"], analysis=True,
        check=lambda f, o, e: _axis_z_check(f, o, e, faces=len(T),
                                            note=f"triangulated {n_quads} polygons"))
    _write(folder, "quads.ply", ply_bytes(V, Q.tolist(), fmt="binary_big_endian", colours=True))
    add("PLY of quads only, big-endian, with normals and colours",
        ["detect", "quads.ply", "--quiet"], EXIT_OK, inputs=["quads.ply"], analysis=True,
        check=lambda f, o, e: _axis_z_check(f, o, e, faces=2 * len(Q),
                                            note=f"triangulated {len(Q)} polygons"))

    # -- unreadable input mesh
    add("input file missing", ["detect", "missing.ply", "--json", "{out}/a.json"],
        EXIT_BAD_INPUT, "no such file")
    (folder / "folder.ply").mkdir()
    add("input is a folder named like a mesh", ["detect", "folder.ply"], EXIT_BAD_INPUT,
        "not a file")
    _write(folder, "mesh.xyz", "1 2 3\n")
    add("unknown extension", ["detect", "mesh.xyz"], EXIT_BAD_INPUT, "unsupported format",
        inputs=["mesh.xyz"])
    _write(folder, "noextension", good)
    add("no extension", ["detect", "noextension"], EXIT_BAD_INPUT, "unsupported format",
        inputs=["noextension"])
    random_words = {".ply": "not a PLY file", ".obj": "binary data", ".off": "binary data",
                    ".stl": "binary STL", ".glb": "glTF", ".gltf": "glTF"}
    for suffix, words in random_words.items():
        _write(folder, f"empty{suffix}", b"")
        add(f"empty {suffix} file", ["detect", f"empty{suffix}"], EXIT_BAD_INPUT, "empty",
            inputs=[f"empty{suffix}"])
        name = _write(folder, f"random{suffix}", rng.bytes(4096))
        add(f"random bytes under {suffix}", ["detect", name, "--json", "{out}/a.json"],
            EXIT_BAD_INPUT, words, inputs=[name])
    raw = good
    header_end = raw.index(b"end_header") + len(b"end_header\n")
    for cut in (3, 40, header_end - 4):
        name = _write(folder, f"cut_header_{cut}.ply", raw[:cut])
        add(f"PLY cut inside its header (at byte {cut})", ["detect", name], EXIT_BAD_INPUT,
            "header", inputs=[name])
    for fraction in (0.0, 0.01, 0.3, 0.7, 0.999):
        cut = header_end + int(fraction * (len(raw) - header_end))
        name = _write(folder, f"cut_{fraction}.ply", raw[:cut])
        add(f"PLY truncated at {fraction:.1%} of its data", ["detect", name], EXIT_BAD_INPUT,
            "truncated", inputs=[name])
    name = _write(folder, "lie_more_vertices.ply", ply_bytes(V, T, vertex_count=3 * len(V)))
    add("PLY header announces more vertices than the file holds", ["detect", name],
        EXIT_BAD_INPUT, "announced", inputs=[name])
    name = _write(folder, "lie_fewer_vertices.ply", ply_bytes(V, T, vertex_count=len(V) - 50))
    add("PLY header announces fewer vertices than the file holds", ["detect", name],
        EXIT_BAD_INPUT, name, inputs=[name])
    name = _write(folder, "lie_more_faces.ply", ply_bytes(V, T, face_count=len(T) + 1))
    add("PLY header announces one face more than the file holds", ["detect", name],
        EXIT_BAD_INPUT, f"truncated: {len(T) + 1} faces announced, {len(T)} read",
        inputs=[name])
    name = _write(folder, "lie_huge.ply", ply_bytes(V, T, vertex_count=10**15))
    add("PLY header announces 10^15 vertices", ["detect", name], EXIT_BAD_INPUT,
        "announced", inputs=[name])
    name = _write(folder, "ascii_lie.ply", ply_bytes(V, T, fmt="ascii", face_count=len(T) + 5))
    add("ASCII PLY with a lying face count", ["detect", name], EXIT_BAD_INPUT,
        "truncated", inputs=[name])
    bad_index = [list(f) for f in T]
    bad_index[17] = [0, 1, len(V) + 1000]
    name = _write(folder, "index_range.ply", ply_bytes(V, bad_index))
    add("PLY face index past the last vertex", ["detect", name], EXIT_BAD_INPUT,
        "out of range", inputs=[name])
    bad_index[17] = [0, 1, -5]
    name = _write(folder, "index_negative.ply", ply_bytes(V, bad_index))
    add("PLY negative face index", ["detect", name], EXIT_BAD_INPUT, "out of range",
        inputs=[name])
    name = _write(folder, "two_sided.ply", ply_bytes(V, [list(f) for f in T[:-1]] + [[0, 1]]))
    add("PLY face with two vertices", ["detect", name], EXIT_BAD_INPUT, "vertices",
        inputs=[name])
    name = _write(folder, "points.ply", ply_bytes(V, []))
    add("PLY point cloud (no faces)", ["detect", name], EXIT_BAD_INPUT, "point cloud",
        inputs=[name])
    nan_V = V.copy()
    nan_V[5] = np.nan
    name = _write(folder, "nan.ply", ply_bytes(nan_V, T))
    add("PLY with a NaN coordinate", ["detect", name], EXIT_BAD_INPUT, "NaN", inputs=[name])
    name = _write(folder, "format.ply", raw.replace(b"binary_little_endian", b"binary_middle"))
    add("PLY of an unknown format", ["detect", name], EXIT_BAD_INPUT, "unknown format",
        inputs=[name])
    name = _write(folder, "coincide.ply", ply_bytes(np.zeros_like(V), T))
    add("all vertices at one point", ["detect", name], EXIT_BAD_INPUT, "coincide",
        inputs=[name])
    name = _write(folder, "tiny.ply", ply_bytes(V[:40], [f for f in T.tolist() if max(f) < 40]))
    add("mesh too small to analyse", ["detect", name], EXIT_BAD_INPUT, "too small",
        inputs=[name])
    name = _write(folder, "wrap.obj", obj_text(V, T).replace("f 1 2 ", "f 4294967301 2 ", 1))
    add("OBJ index 4294967301 (no wrap-around to 4)", ["detect", name], EXIT_BAD_INPUT,
        "4294967301 out of range", inputs=[name])
    name = _write(folder, "zero.obj", obj_text(V, T) + "f 0 1 2\n")
    add("OBJ index 0", ["detect", name], EXIT_BAD_INPUT, "out of range", inputs=[name])
    name = _write(folder, "junk.obj", obj_text(V, T) + "\x07\x08junk line\n" * 124)
    add("OBJ with 124 junk lines", ["detect", name], EXIT_BAD_INPUT, "not OBJ", inputs=[name])
    name = _write(folder, "cut.off", f"OFF\n{len(V)} {len(T)} 0\n"
                  + "\n".join(f"{x} {y} {z}" for x, y, z in V[: len(V) // 2]) + "\n")
    add("OFF truncated in its vertices", ["detect", name], EXIT_BAD_INPUT,
        f"truncated: {len(V)} vertices announced, {len(V) // 2} read", inputs=[name])
    name = _write(folder, "words.off", "OFF\n3 1 0\na b c\n0 0 0\n1 1 1\n3 0 1 2\n")
    add("OFF with words for numbers", ["detect", name], EXIT_BAD_INPUT, "is not a number",
        inputs=[name])
    stl = stl_bytes(V, T)
    name = _write(folder, "cut.stl", stl[: len(stl) // 2])
    add("binary STL truncated", ["detect", name], EXIT_BAD_INPUT, "truncated", inputs=[name])
    text_stl = stl_bytes(V, T, ascii=True)
    name = _write(folder, "cut_ascii.stl", text_stl[: len(text_stl) // 2])
    add("ASCII STL truncated", ["detect", name], EXIT_BAD_INPUT, "truncated", inputs=[name])
    glb = glb_bytes(V, T)
    name = _write(folder, "cut.glb", glb[: len(glb) // 2])
    add("GLB truncated", ["detect", name], EXIT_BAD_INPUT, "glTF", inputs=[name])
    name = _write(folder, "scene.gltf", json.dumps({"asset": {"version": "2.0"}, "meshes": []}))
    add("glTF without a mesh", ["detect", name], EXIT_BAD_INPUT, "no triangle mesh",
        inputs=[name])

    # -- outputs
    add("--json into a missing folder", ["detect", "tris.ply", "--json", "{out}/no/a.json"],
        EXIT_BAD_INPUT, "does not exist", inputs=["tris.ply"])
    unwritable = "/proc" if os.geteuid() == 0 else None
    if unwritable is None:
        locked = out_folder()
        os.chmod(folder / locked, 0o555)
        unwritable = locked
    add("--json into a folder that cannot be written", ["detect", "tris.ply", "--json",
        f"{unwritable}/a.json"], EXIT_BAD_INPUT, "cannot write", inputs=["tris.ply"])
    add("--json onto a folder", ["detect", "tris.ply", "--json", "{out}"], EXIT_BAD_INPUT,
        "extension", inputs=["tris.ply"])
    os.mkdir(folder / "dir.json")
    add("--json onto a folder named x.json", ["detect", "tris.ply", "--json", "dir.json"],
        EXIT_BAD_INPUT, "is a folder", inputs=["tris.ply"])
    add("--support-npy without .npy", ["detect", "tris.ply", "--support-npy", "{out}/support"],
        EXIT_BAD_INPUT, "extension", inputs=["tris.ply"])
    add("detect: --json fine, --support-npy unwritable (checked before any work)",
        ["detect", "tris.ply", "--json", "{out}/a.json", "--support-npy",
         f"{unwritable}/s.npy"], EXIT_BAD_INPUT, "cannot write", inputs=["tris.ply"])
    os.symlink("/dev/full", folder / "full.json")
    add("--json a link to /dev/full", ["detect", "tris.ply", "--json", "full.json"],
        EXIT_BAD_INPUT, "not a regular file", inputs=["tris.ply"])
    add("disk full while writing (file-size limit)", ["repair", "intact.ply", "--out",
        "{out}/r.ply", "--axis-json", "axis_z.json", "--quiet"], EXIT_BAD_INPUT,
        "could not be written", inputs=["intact.ply"], file_size_limit=20000)
    add("--out is the input", ["repair", "pot.ply", "--out", "pot.ply"], EXIT_BAD_INPUT,
        "is the input mesh", inputs=["pot.ply"])
    os.symlink("pot.ply", folder / "link.ply")
    add("--out is a link to the input", ["repair", "pot.ply", "--out", "link.ply"],
        EXIT_BAD_INPUT, "is the input mesh", inputs=["pot.ply"])
    os.link(folder / "pot.ply", folder / "hardlink.ply")
    add("--out is a hard link to the input", ["repair", "pot.ply", "--out", "hardlink.ply"],
        EXIT_BAD_INPUT, "is the input mesh", inputs=["pot.ply", "hardlink.ply"])
    add("--out is the input, forced, with an unwritable --json (checked before any work)",
        ["repair", "pot.ply", "--out", "pot.ply", "--force-overwrite-input", "--json",
         f"{unwritable}/r.json"], EXIT_BAD_INPUT, "cannot write", inputs=["pot.ply"])
    write_mesh(folder / "forced.ply", whole_V, whole_T)
    forced_inode = os.stat(folder / "forced.ply").st_ino
    add("--out is the input, with --force-overwrite-input (replaced whole, at the end)",
        ["repair", "forced.ply", "--out", "forced.ply", "--force-overwrite-input",
         "--axis-json", "axis_z.json", "--quiet"], EXIT_OK, inputs=["axis_z.json"],
        check=lambda f, o, e: _replaced_whole(f / "forced.ply", len(whole_T), forced_inode))
    add("--out equal to --fill-out", ["repair", "pot.ply", "--out", "{out}/r.ply",
        "--fill-out", "{out}/r.ply"], EXIT_BAD_INPUT, "same file as --out", inputs=["pot.ply"])
    add("--out with an unknown extension", ["repair", "pot.ply", "--out", "{out}/r.step"],
        EXIT_BAD_INPUT, "extension", inputs=["pot.ply"])
    add("repair: meshes fine, --json unwritable (checked before any work)",
        ["repair", "pot.ply", "--out", "{out}/r.ply", "--fill-out", "{out}/f.ply",
         "--json", f"{unwritable}/r.json"], EXIT_BAD_INPUT, "cannot write",
        inputs=["pot.ply"])
    add("unwritable --piece-out", ["repair", "pot.ply", "--out", "{out}/r.ply", "--piece-out",
        f"{unwritable}/p.stl"], EXIT_BAD_INPUT, "cannot write", inputs=["pot.ply"])
    add("intact vessel with --fill-out (empty fill: skipped, said)",
        ["repair", "intact.ply", "--out", "{out}/r.ply", "--fill-out", "{out}/f.ply",
         "--axis-json", "axis_z.json", "--json", "{out}/r.json"],
        EXIT_OK, "wrote", inputs=["intact.ply", "axis_z.json"],
        outputs=["{out}/r.ply", "{out}/r.json"], analysis=True,
        check=lambda f, o, e: _fill_skipped(f, e))

    # -- --axis-json
    bad_axes = {
        "not JSON": ("{", "not valid JSON"),
        "a list, not an object": ("[1, 2, 3]", "JSON object"),
        "no axis": ("{}", "no 'axis'"),
        "direction of booleans": ('{"axis": {"direction": [true, false, false], '
                                  '"point": [0, 0, 0]}}', "three finite numbers"),
        "direction of two numbers": ('{"axis": {"direction": [0, 1], "point": [0, 0, 0]}}',
                                     "three finite numbers"),
        "direction of strings": ('{"axis": {"direction": ["0", "0", "1"], '
                                 '"point": [0, 0, 0]}}', "three finite numbers"),
        "NaN in the point": ('{"axis": {"direction": [0, 0, 1], "point": [NaN, 0, 0]}}',
                             "three finite numbers"),
        "1e999 in the point": ('{"axis": {"direction": [0, 0, 1], "point": [1e999, 0, 0]}}',
                               "three finite numbers"),
        "zero direction": ('{"axis": {"direction": [0, 0, 0], "point": [0, 0, 0]}}', "zero"),
        "'parameters' a string": ('{"axis": {"direction": [0, 0, 1], "point": [0, 0, 0]}, '
                                  '"parameters": "fast"}', "'parameters' must be an object"),
        "support threshold 7": ('{"axis": {"direction": [0, 0, 1], "point": [0, 0, 0]}, '
                                '"parameters": {"support_threshold": 7}}', "support_threshold"),
        "nested 100000 deep": ("[" * 100000 + "]" * 100000, "axis"),
    }
    for i, (what, (text, words)) in enumerate(bad_axes.items()):
        name = _write(folder, f"axis_{i}.json", text)
        add(f"--axis-json: {what}", ["repair", "pot.ply", "--out", "{out}/r.ply",
            "--axis-json", name], EXIT_BAD_INPUT, words, inputs=["pot.ply", name])
    _write(folder, "axis_latin1.json", b'{"axis": "\xe9\xff"}')
    add("--axis-json: not UTF-8", ["repair", "pot.ply", "--out", "{out}/r.ply",
        "--axis-json", "axis_latin1.json"], EXIT_BAD_INPUT, "not a text file",
        inputs=["pot.ply"])

    # -- --support-npy
    n = len(pot.V)
    np.savez(folder / "support.npz", support=np.ones(n))
    supports = {"short.npy": (np.ones(10), "values for"),
                "complex.npy": (np.ones(n, dtype=complex), "complex"),
                "huge.npy": (np.full(n, 1e300), "outside [0, 1]"),
                "negative.npy": (-np.ones(n), "outside [0, 1]"),
                "nan.npy": (np.full(n, np.nan), "NaN"),
                "two_d.npy": (np.ones((n, 2)), "values for"),
                "strings.npy": (np.array(["a"] * n), "type")}
    for name, (values, _) in supports.items():
        np.save(folder / name, values)
    np.save(folder / "objects.npy", np.array([None] * n, dtype=object), allow_pickle=True)
    supports["objects.npy"] = (None, "not a readable .npy")
    _write(folder, "bytes.npy", rng.bytes(300))
    supports["bytes.npy"] = (None, "not a readable .npy")
    supports["support.npz"] = (None, ".npz archive")
    for name, (_, words) in supports.items():
        add(f"--support-npy: {name}", ["repair", "pot.ply", "--out", "{out}/r.ply",
            "--axis-json", "axis_z.json", "--support-npy", name], EXIT_BAD_INPUT, words,
            inputs=["pot.ply", name])
    add("--support-npy without --axis-json", ["repair", "pot.ply", "--out", "{out}/r.ply",
        "--support-npy", "short.npy"], EXIT_BAD_INPUT, "needs --axis-json",
        inputs=["pot.ply"])

    # -- arguments
    add("unknown command", ["frobnicate", "pot.ply"], EXIT_BAD_INPUT, "invalid choice")
    add("--seed not a number", ["detect", "pot.ply", "--seed", "x"], EXIT_BAD_INPUT,
        "invalid int")
    add("unknown --mode", ["repair", "pot.ply", "--out", "{out}/r.ply", "--mode", "mirror"],
        EXIT_BAD_INPUT, "invalid choice")
    add("repair without --out", ["repair", "pot.ply"], EXIT_BAD_INPUT, "--out")
    return cases


def _replaced_whole(path, n_faces, old_inode):
    from core.meshio import read_mesh

    assert os.stat(path).st_ino != old_inode  # a new file renamed over the old one
    assert len(read_mesh(path)[1]) == n_faces  # intact: the repaired mesh is the input


def _fill_skipped(folder, stderr):
    assert "--fill-out not written: nothing is missing" in stderr, stderr


# ---------------------------------------------------------------------------- running

def digest(path):
    path = Path(path)
    if path.is_symlink() or not path.is_file():
        return None
    return hashlib.sha256(path.read_bytes()).hexdigest()


def listing(folder):
    return sorted(p.name for p in Path(folder).iterdir())


def run_forked(argv, cwd, *, timeout=300, file_size_limit=None, target=None):
    """Run ``core.cli.main(argv)`` (or `target()`) in a forked child.

    Returns
    -------
    (int, str, str)
        Exit status (minus the signal number if a signal ended it), stdout, stderr.
    """
    with tempfile.TemporaryFile() as out, tempfile.TemporaryFile() as err:
        pid = os.fork()
        if pid == 0:  # the child: never returns
            code = 1
            try:
                faulthandler.disable()  # a crash is the parent's to report, as a signal
                os.chdir(cwd)
                os.dup2(out.fileno(), 1)
                os.dup2(err.fileno(), 2)
                sys.stdout = open(1, "w", closefd=False)
                sys.stderr = open(2, "w", closefd=False)
                signal.signal(signal.SIGINT, signal.default_int_handler)
                signal.signal(signal.SIGTERM, signal.SIG_DFL)
                if file_size_limit is not None:
                    resource.setrlimit(resource.RLIMIT_FSIZE, (file_size_limit,) * 2)
                if target is not None:
                    code = target()
                else:
                    code = core.cli.main(argv)
            except SystemExit as stop:
                code = stop.code if isinstance(stop.code, int) else 1
            except BaseException:
                traceback.print_exc()
                code = 1
            finally:
                with _suppress():
                    sys.stdout.flush()
                    sys.stderr.flush()
                os._exit(code)
        deadline = time.monotonic() + timeout
        while True:
            done, status = os.waitpid(pid, os.WNOHANG)
            if done:
                break
            if time.monotonic() > deadline:
                os.kill(pid, signal.SIGKILL)
                os.waitpid(pid, 0)
                raise TimeoutError(f"{argv} took over {timeout} s")
            time.sleep(0.01)
        code = os.waitstatus_to_exitcode(status)
        out.seek(0)
        err.seek(0)
        return code, out.read().decode(errors="replace"), err.read().decode(errors="replace")


class _suppress:
    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return True


def run_case(case, folder):
    """Run one case in `folder` and check its outcome; return (code, stderr's last line)."""
    folder = Path(folder)
    before = {name: digest(folder / name) for name in case.inputs}
    out_before = listing(folder / case.out) if case.out else []
    folder_before = listing(folder)
    code, stdout, stderr = run_forked(case.argv, folder, file_size_limit=case.file_size_limit)
    lines = stderr.strip().splitlines()
    where = f"{case.name}: {' '.join(case.argv)} -> {code}\n{stderr}"
    assert "Traceback" not in stderr, where
    assert code == case.code, where
    if code != EXIT_OK:
        assert len(lines) == 1, where
    if case.words:
        assert lines and case.words in lines[-1], where
    for name, value in before.items():
        assert digest(folder / name) == value, f"{where}\n{name} changed"
    assert listing(folder) == folder_before, f"{where}\nfiles appeared or vanished"
    out_after = listing(folder / case.out) if case.out else []
    expected = sorted(set(out_before) | {Path(p).name for p in case.outputs})
    assert out_after == expected, f"{where}\n{case.out} holds {out_after}, not {expected}"
    for claimed in case.outputs:
        assert (folder / claimed).stat().st_size > 0, where
        if code == EXIT_OK and "wrote" in stderr:
            assert claimed in stderr, where
    if case.check is not None:
        case.check(folder, stdout, stderr)
    if not lines and stdout.startswith("{"):  # a quiet run that worked: its notes
        return code, "(JSON on stdout; notes: " + "; ".join(json.loads(stdout)["notes"]) + ")"
    return code, lines[-1] if lines else ""


def _signal_during_analysis(folder, signum):
    """Send `signum` to a real ``python -m core detect`` once its analysis has started."""
    import subprocess

    folder = Path(folder)
    out = folder / f"signal{signum}"
    out.mkdir(exist_ok=True)
    before = digest(folder / "pot.ply")
    proc = subprocess.Popen([sys.executable, "-m", "core", "detect", str(folder / "pot.ply"),
                             "--json", str(out / "a.json"), "--support-npy",
                             str(out / "s.npy")],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    first = proc.stderr.readline()  # the first progress line: the analysis is running
    proc.send_signal(signum)
    _, rest = proc.communicate(timeout=120)
    lines = [line for line in (first + rest).splitlines() if not line.startswith("[")]
    where = f"signal {signum}: {first + rest}"
    assert first.startswith("["), where
    assert proc.returncode == EXIT_INTERRUPTED and "Traceback" not in rest, where
    assert len(lines) == 1 and "no partial file" in lines[0], where
    assert listing(out) == [] and digest(folder / "pot.ply") == before, where
    return proc.returncode, lines[0]


def _signal_during_write(folder, signum, stage_first):
    """Interrupt a run while it writes its second output over an existing file."""
    from types import SimpleNamespace

    from core.command import run_command
    from core.outputs import OutputSet

    folder = Path(folder)
    out = folder / f"write{signum}{int(stage_first)}"
    out.mkdir(exist_ok=True)
    (out / "old.ply").write_bytes(b"the previous file")

    def write_then_die(tmp):
        with open(tmp, "wb") as handle:
            handle.write(b"x" * 100000)
            handle.flush()
            os.kill(os.getpid(), signum)
            handle.write(b"never" * 100000)

    def run(args):
        with OutputSet() as outputs:
            if stage_first:
                outputs.json(out / "a.json", {"written": "first"})
            outputs.stage(out / "old.ply", write_then_die)
        return EXIT_OK

    code, _, stderr = run_forked([], folder, target=lambda: run_command(run, SimpleNamespace()))
    lines = stderr.strip().splitlines()
    where = f"write, signal {signum}: {code} {stderr}"
    assert code == EXIT_INTERRUPTED and len(lines) == 1 and "Traceback" not in stderr, where
    assert listing(out) == ["old.ply"], where
    assert (out / "old.ply").read_bytes() == b"the previous file", where
    return code, lines[0]


def interrupt_cases(folder):
    """(class, command, check) for Ctrl+C and SIGTERM; each check returns (code, line)."""
    return [
        ("Ctrl+C (SIGINT) during detection", ["detect", "pot.ply", "--json", "a.json"],
         lambda: _signal_during_analysis(folder, signal.SIGINT)),
        ("SIGTERM during detection", ["detect", "pot.ply", "--json", "a.json"],
         lambda: _signal_during_analysis(folder, signal.SIGTERM)),
        ("SIGTERM while a mesh is written over an existing file", ["(a run writing one file)"],
         lambda: _signal_during_write(folder, signal.SIGTERM, False)),
        ("Ctrl+C while the second of two outputs is written", ["(a run writing two outputs)"],
         lambda: _signal_during_write(folder, signal.SIGINT, True)),
        ("SIGTERM while the second of two outputs is written", ["(a run writing two outputs)"],
         lambda: _signal_during_write(folder, signal.SIGTERM, True)),
    ]


def write_table(rows, path=RESULTS):
    """Write the Markdown table of classes and outcomes."""
    text = ["# The command line on awkward and broken files and arguments", "",
            "Written by `python tests/fuzz_corpus.py` (the corpus of `tests/test_fuzz.py`). "
            "Every case was checked: the exit code, one line on stderr for a failure, no "
            "traceback, the input files unchanged, no output file (and no temporary file) "
            "left by a failed run, each output claimed present. Exit codes: 0 it ran, "
            "2 bad input or arguments, 3 the analysis failed, 130 interrupted.", "",
            "| class | command | exit | stderr (last line) |", "|---|---|---|---|"]
    for case, code, line in rows:
        command = " ".join(case.argv)
        if len(command) > 70:
            command = command[:67] + "..."
        line = line.replace("|", "\\|")
        text.append(f"| {case.name} | `{command}` | {code} | {line} |")
    path.write_text("\n".join(text) + "\n")


def main():
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        cases = make_corpus(tmp)
        for case in cases:
            code, line = run_case(case, tmp)
            rows.append((case, code, line))
            print(f"{code:3d}  {case.name}: {line}", flush=True)
        for name, command, check in interrupt_cases(tmp):
            code, line = check()
            rows.append((Case(name, command, code), code, line))
            print(f"{code:3d}  {name}: {line}", flush=True)
    write_table(rows)
    print(f"{len(rows)} cases, all as promised; table in {RESULTS.relative_to(ROOT)}")


if __name__ == "__main__":
    main()
