"""`python -m core batch` / `core.batch.run_batch` on a small generated collection."""

import csv
import json
import os
import shutil
import signal
import struct
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from helpers import box_mesh, broken_pot, interruptible
from pngs import near, read_png

from core import batch
from core.axis import Axis
from core.meshio import read_mesh, write_mesh
from core.thumbnail import AXIS_RGB, SUPPORTED_RGB

ROOT = Path(__file__).resolve().parents[1]
POTS = 8
BAD = {"garbage.ply": "invalid", "empty.obj": "invalid", "cloud.obj": "invalid",
       "box.off": "no_axis"}


@pytest.fixture(scope="module")
def collection(tmp_path_factory):
    """8 broken pots (two in a subfolder) with their true axes, and four bad scans."""
    folder = tmp_path_factory.mktemp("collection")
    (folder / "store").mkdir()
    truth = {}
    for i in range(POTS):
        pot = broken_pot(0.6 if i % 2 else 1.0, seed=40 + i, n_vertices=4000, noise=0.05)
        rel = f"store/pot{i}.ply" if i < 2 else f"pot{i}.ply"
        write_mesh(folder / rel, pot.V, pot.F)
        truth[rel] = pot.axis
    (folder / "garbage.ply").write_bytes(b"ply\nformat nonsense 9\n\x00\x01\x02")
    (folder / "empty.obj").write_text("")
    cloud = np.random.default_rng(1).normal(size=(300, 3))
    (folder / "cloud.obj").write_text("".join(f"v {x} {y} {z}\n" for x, y, z in cloud))
    write_mesh(folder / "box.off", *box_mesh())
    (folder / "notes.txt").write_text("not a scan: folders are searched for meshes only")
    return folder, truth


@pytest.fixture(scope="module")
def first_run(collection, tmp_path_factory):
    folder, _ = collection
    out = tmp_path_factory.mktemp("out")
    rows = batch.run_batch([folder], out, jobs=2, seed=1, quiet=True)
    return out, rows


def test_every_scan_has_one_row_with_its_status(collection, first_run):
    _, truth = collection
    out, rows = first_run
    assert [r["path"] for r in rows] == sorted([*truth, *BAD])
    by_path = {r["path"]: r for r in rows}
    for rel, axis in truth.items():
        row = by_path[rel]
        assert row["status"] == "ok", row
        assert Axis(row["direction"], row["point"]).angle_to(axis) < 3
        assert row["confidence"] >= 0.5 and 0 < row["support_fraction"] <= 1
        stem = rel[:-4]
        assert sorted(row["outputs"]) == [f"{stem}.json", f"{stem}.png", f"{stem}.support.npy"]
        doc = json.loads((out / f"{stem}.json").read_text())
        assert doc["mesh"]["vertices"] == row["vertices"] and doc["parameters"]["seed"] == 1
        assert np.load(out / f"{stem}.support.npy").shape == (row["vertices"],)
    for rel, status in BAD.items():
        assert by_path[rel]["status"] == status and by_path[rel]["error"], by_path[rel]
    assert "no faces" in by_path["cloud.obj"]["error"]
    assert by_path["box.off"]["direction"] is None
    # Nothing half-written is left behind.
    assert not list(out.rglob("*.tmp"))


def test_summary_files_hold_the_rows(first_run):
    out, rows = first_run
    with open(out / "summary.csv", newline="") as stream:
        table = list(csv.DictReader(stream))
    assert [t["path"] for t in table] == [r["path"] for r in rows]
    assert tuple(table[0]) == batch.SUMMARY_COLUMNS
    for line, row in zip(table, rows, strict=True):
        assert line["status"] == row["status"]
        if row["direction"] is not None:
            assert float(line["direction_y"]) == pytest.approx(row["direction"][1], abs=1e-5)
    lines = [json.loads(x) for x in (out / "summary.jsonl").read_text().splitlines()]
    assert lines == rows


def test_thumbnail_shows_support_and_axis(collection, first_run):
    out, _ = first_run
    image = read_png((out / "pot2.png").read_bytes())
    assert image.shape == (220, 441, 3)
    for view in (image[:, :220], image[:, 221:]):
        assert near(view, SUPPORTED_RGB).sum() > 2000
        assert near(view, AXIS_RGB).sum() > 20  # where the axis is in front of the surface
    # The box has no axis: grey, no support colour, no axis line.
    box = read_png((out / "box.png").read_bytes())
    assert near(box, SUPPORTED_RGB).sum() == 0 and near(box, AXIS_RGB).sum() == 0


def _mtimes(out):
    return {p: p.stat().st_mtime_ns for p in out.rglob("*") if p.is_file()
            and p.name not in ("summary.csv", "summary.jsonl", "report.html")}


def _must_not_run(task):
    raise AssertionError(f"{task['rel']} was redone")


def _redone(task):
    """A stand-in scan that only says that it ran: what runs is the batch layer's choice."""
    row = batch.empty_row(task["rel"])
    row.update(status="ok", error="redone", seconds=0.0)
    return {"row": row, "files": {}}


def test_resumed_run_does_no_work(collection, first_run, tmp_path):
    folder, _ = collection
    first, rows = first_run
    out = tmp_path / "out"
    shutil.copytree(first, out)
    before = _mtimes(out)
    again = batch.run_batch([folder], out, jobs=2, seed=1, quiet=True, work=_must_not_run)
    assert again == rows and _mtimes(out) == before
    assert (out / "summary.csv").read_bytes() == (first / "summary.csv").read_bytes()


def test_force_other_parameters_or_a_changed_input_redo_a_scan(collection, first_run, tmp_path):
    folder, _ = collection
    scans, out = tmp_path / "scans", tmp_path / "out"
    shutil.copytree(folder, scans)  # same sizes and modification times: resumable
    shutil.copytree(first_run[0], out)

    def redone(path, **options):
        return batch.run_batch([scans / path], out, quiet=True, work=_redone,
                               **{"seed": 1, **options})[0]["error"] == "redone"

    assert not redone("pot3.ply")
    assert redone("pot3.ply", force=True)
    assert redone("pot4.ply", seed=2)
    info = (scans / "pot5.ply").stat()
    os.utime(scans / "pot5.ply", ns=(info.st_atime_ns, info.st_mtime_ns + 10**9))
    assert redone("pot5.ply")
    assert not redone("pot6.ply")


def _kill_self_on_pot6(task):
    if task["rel"] == "pot6.ply":
        os.kill(os.getpid(), signal.SIGKILL)
    return batch.process_scan(task)


def _hang_on_pot6(task):
    if task["rel"] == "pot6.ply":
        time.sleep(600)
    return batch.process_scan(task)


def test_worker_crash_is_one_failed_row(collection, tmp_path):
    folder, _ = collection
    paths = [folder / f"pot{i}.ply" for i in (5, 6)]
    rows = batch.run_batch(paths, tmp_path, jobs=2, quiet=True, work=_kill_self_on_pot6)
    status = {r["path"]: r["status"] for r in rows}
    assert status == {"pot5.ply": "ok", "pot6.ply": "crashed"}
    assert "SIGKILL" in rows[1]["error"]
    assert not (tmp_path / "pot6.batch.json").exists()


def _when_started(task):
    """A stand-in scan that says when it ran (the monotonic clock is the machine's)."""
    row = batch.empty_row(task["rel"])
    row.update(status="ok", error=repr(time.monotonic()), seconds=0.0)
    return {"row": row, "files": {}}


def test_largest_scans_run_first(collection, tmp_path):
    folder, _ = collection
    paths = sorted(folder.glob("*.*"))
    rows = batch.run_batch(paths, tmp_path, jobs=1, quiet=True, work=_when_started)
    assert [r["path"] for r in rows] == [p.name for p in paths]  # rows in path order
    run_order = [r["path"] for r in sorted(rows, key=lambda r: float(r["error"]))]
    sizes = {p.name: p.stat().st_size for p in paths}
    assert len(set(sizes.values())) > 3
    assert [sizes[name] for name in run_order] == sorted(sizes.values(), reverse=True)


def test_timeouts(collection, tmp_path, monkeypatch):
    folder, _ = collection
    # Cooperative: detection stops at its next stage once over the limit.
    rows = batch.run_batch([folder / "pot2.ply"], tmp_path / "a", timeout=1e-3, quiet=True)
    assert rows[0]["status"] == "timeout" and rows[0]["outputs"] == []
    assert not (tmp_path / "a" / "pot2.json").exists()
    # A worker stuck where it cannot stop itself is killed.
    monkeypatch.setattr(batch, "KILL_GRACE", 0.5)
    t0 = time.monotonic()
    rows = batch.run_batch([folder / "pot6.ply"], tmp_path / "b", timeout=1, quiet=True,
                           work=_hang_on_pot6)
    assert rows[0]["status"] == "timeout" and "stopped" in rows[0]["error"]
    assert time.monotonic() - t0 < 60


def test_repair_outputs(collection, tmp_path):
    folder, truth = collection
    rows = batch.run_batch([folder / "store" / "pot1.ply"], tmp_path, repair="revolve", piece=True,
                           profile_svg=True, quiet=True)
    row = rows[0]
    assert row["status"] == "ok" and row["fill_faces"] > 0
    for name in ("pot1.repaired.ply", "pot1.fill.ply", "pot1.piece.ply", "pot1.profile.svg",
                 "pot1.repair.json"):
        assert name in row["outputs"] and (tmp_path / name).stat().st_size > 0
    _, F = read_mesh(tmp_path / "pot1.repaired.ply")
    assert len(F) > 1000
    doc = json.loads((tmp_path / "pot1.repair.json").read_text())
    assert Axis.from_dict(doc["axis"]).angle_to(truth["store/pot1.ply"]) < 3


def test_measurements_become_summary_columns(collection, tmp_path):
    from core.detect import detect_axis
    from core.measure import measure

    folder, _ = collection
    path = folder / "store" / "pot1.ply"
    rows = batch.run_batch([path], tmp_path, measure=True, refits=0, seed=1, quiet=True)
    assert rows[0]["status"] == "ok" and "pot1.measure.json" in rows[0]["outputs"]
    V, F = read_mesh(path)
    found = detect_axis(V, F, rng=1)
    direct = measure(V, F, found.axis, found.support_mask, refits=0, rng=1)
    with open(tmp_path / "summary.csv", newline="") as stream:
        line = next(csv.DictReader(stream))
    units = {"capacity": "l", "material_volume": "l", "rim_eve": "share", "base_eve": "share"}
    assert direct.figures and direct.reasons  # a cut pot: some figures, not all
    for name, figure in direct.figures.items():
        column = f"{name}_{units.get(name, 'mm')}"
        assert float(line[column]) == pytest.approx(figure.value, rel=1e-5)
        assert float(line[f"{column}_pm"]) == pytest.approx(figure.plusminus, rel=1e-5)
    for name in direct.reasons:  # figures it could not measure: empty cells
        assert line[f"{name}_{units.get(name, 'mm')}"] == ""
    assert "Rim diameter" in (tmp_path / "report.html").read_text()


def test_inputs_outputs_and_names(collection, tmp_path):
    folder, _ = collection
    # Globs are relative to their fixed part; folders skip the output folder inside them.
    scans = batch.collect_scans([str(folder / "store" / "*.ply")])
    assert [rel for _, rel in scans] == ["pot0.ply", "pot1.ply"]
    inner = folder / "store"
    batch.run_batch([inner / "pot0.ply"], inner / "results", quiet=True)
    assert [rel for _, rel in batch.collect_scans([inner], out=inner / "results")] == \
        ["pot0.ply", "pot1.ply"]
    assert batch.output_stems(["a/pot.ply", "a/pot.obj", "b.ply"]) == \
        ["a/pot_ply", "a/pot_obj", "b"]
    for bad in ([tmp_path / "missing.ply"], [str(tmp_path / "*.stl")], [tmp_path]):
        with pytest.raises(ValueError):
            batch.collect_scans(bad)
    with pytest.raises(ValueError, match="need --repair"):
        batch.run_batch([folder], tmp_path, piece=True)


def run_cli(*args, **kwargs):
    return subprocess.Popen([sys.executable, "-m", "core", "batch", *map(str, args)], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=interruptible, **kwargs)


@pytest.mark.parametrize("extra", [[], ["--piece"], ["--jobs", "0"], ["--timeout", "-1"]])
def test_bad_arguments_exit_2_with_one_line(collection, tmp_path, extra):
    folder, _ = collection
    inputs = [tmp_path / "missing_folder"] if not extra else [folder]
    proc = run_cli(*inputs, "--out", tmp_path / "out", *extra)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 2
    lines = err.strip().splitlines()
    assert "Traceback" not in err and lines[-1].startswith(("error:", "python -m core"))
    assert not (tmp_path / "out" / "summary.csv").exists()


def test_ctrl_c_keeps_finished_rows_and_rerun_finishes(collection, tmp_path):
    source, _ = collection
    folder = tmp_path / "scans"
    folder.mkdir()
    names = ["pot2.ply", "pot3.ply", "garbage.ply", "box.off"]
    for name in names:
        shutil.copy2(source / name, folder / name)
    out = tmp_path / "out"
    proc = run_cli(folder, "--out", out, "--jobs", "1", "--seed", "1")
    deadline = time.monotonic() + 120
    while not list(out.rglob("*.batch.json")) and time.monotonic() < deadline:
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err
    assert "interrupted" in err and "Traceback" not in err
    assert not list(out.rglob("*.tmp")) and not list(out.rglob(".*"))
    with open(out / "summary.csv", newline="") as stream:
        done = list(csv.DictReader(stream))
    total = len(names)
    assert 1 <= len(done) < total
    kept = _mtimes(out)
    proc = run_cli(folder, "--out", out, "--jobs", "2", "--seed", "1", "--quiet")
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 0 and err == ""
    with open(out / "summary.csv", newline="") as stream:
        assert len(list(csv.DictReader(stream))) == total
    after = _mtimes(out)
    assert all(after[path] == kept[path] for path in kept)


def _comparable(rows):
    return [{k: v for k, v in row.items() if k != "seconds"} for row in rows]


@pytest.fixture(scope="module")
def dask_cluster():
    import distributed

    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", dashboard_address=None) as cluster:
        yield cluster


def test_dask_cluster_gives_the_process_pool_summary(collection, first_run, dask_cluster,
                                                     tmp_path):
    folder, _ = collection
    names = ["pot2.ply", "pot3.ply", "pot4.ply", *BAD]
    rows = [r for r in first_run[1] if r["path"] in names]
    on_dask = batch.run_batch([folder / name for name in names], tmp_path, seed=1,
                              scheduler=dask_cluster.scheduler_address, quiet=True)
    assert len(on_dask) == len(names) and _comparable(on_dask) == _comparable(rows)
    assert (tmp_path / "pot3.png").read_bytes() == (first_run[0] / "pot3.png").read_bytes()


def _scan_environment(task):
    """What a scan process sees: its BLAS thread and allocator variables."""
    row = batch.empty_row(task["rel"])
    row.update(status="ok", error=" ".join(f"{name}={os.environ.get(name)}" for name in
                                           ("OMP_NUM_THREADS", "MALLOC_TRIM_THRESHOLD_")))
    return {"row": row, "files": {}}


def test_dask_scans_run_in_a_killable_process_of_their_own(collection, dask_cluster, tmp_path,
                                                           monkeypatch):
    from distributed import Client

    folder, _ = collection
    address = dask_cluster.scheduler_address
    # One BLAS thread and glibc's own allocator settings, not the nanny's.
    rows = batch.run_batch([folder / "pot5.ply"], tmp_path / "a", scheduler=address,
                           quiet=True, work=_scan_environment)
    assert rows[0]["error"] == "OMP_NUM_THREADS=1 MALLOC_TRIM_THRESHOLD_=None"
    # A scan stuck where it cannot stop itself is killed at the time limit (plus the grace).
    monkeypatch.setattr(batch, "KILL_GRACE", 0.5)
    t0 = time.monotonic()
    rows = batch.run_batch([folder / "pot6.ply"], tmp_path / "b", timeout=1, scheduler=address,
                           quiet=True, work=_hang_on_pot6)
    assert rows[0]["status"] == "timeout" and "stopped" in rows[0]["error"]
    assert time.monotonic() - t0 < 30
    # A scan that kills its process is one row; the other scan and the Dask workers go on.
    rows = batch.run_batch([folder / f"pot{i}.ply" for i in (5, 6)], tmp_path / "c",
                           scheduler=address, quiet=True, work=_kill_self_on_pot6)
    assert {r["path"]: r["status"] for r in rows} == {"pot5.ply": "ok", "pot6.ply": "crashed"}
    assert "SIGKILL" in rows[1]["error"]
    with Client(address, set_as_default=False) as client:
        assert len(client.nthreads()) == 2


def test_unreachable_scheduler_is_a_bad_argument(collection, tmp_path, monkeypatch):
    folder, _ = collection
    monkeypatch.setattr(batch, "DASK_CONNECT_TIMEOUT", 1)
    with pytest.raises(ValueError, match="cannot reach"):
        batch.run_batch([folder / "pot2.ply"], tmp_path, scheduler="tcp://127.0.0.1:9",
                        quiet=True)


CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
                  "--disable-component-update", "--disable-sync", "--no-first-run"]


def chromium(tmp_path, *args):
    for name in ("chromium", "chromium-browser"):
        if shutil.which(name):
            break
    else:
        pytest.fail("Chromium is missing: scripts/test.sh installs Debian's chromium package")
    profile = tmp_path / f"profile{len(list(tmp_path.glob('profile*')))}"
    return subprocess.run([shutil.which(name), *CHROMIUM_FLAGS, f"--user-data-dir={profile}",
                           *map(str, args)], capture_output=True, text=True, timeout=120)


def test_report_opens_in_chromium_with_every_thumbnail(first_run, tmp_path):
    out, rows = first_run
    report = out / "report.html"
    dom = chromium(tmp_path, "--window-size=1400,4000", "--virtual-time-budget=10000",
                   "--dump-dom", report.as_uri()).stdout
    body = dom[dom.index("<tbody>"):dom.index("</tbody>")]
    assert body.count("<tr") == len(rows)
    with_thumbnail = sum(any(n.endswith(".png") for n in r["outputs"]) for r in rows)
    assert with_thumbnail == POTS + 1  # and the box
    assert body.count('data-loaded="yes"') == with_thumbnail and "thumbnail missing" not in body
    for row in rows:
        assert f">{row['path']}<" in body
    shot = tmp_path / "report.png"
    chromium(tmp_path, "--window-size=1300,1000", f"--screenshot={shot}", report.as_uri())
    data = shot.read_bytes()
    assert data[:8] == b"\x89PNG\r\n\x1a\n" and struct.unpack(">II", data[16:24]) == (1300, 1000)
    assert len(data) > 50_000  # a page of thumbnails, not a blank one


def test_report_shows_a_missing_thumbnail(first_run, tmp_path):
    out, _ = first_run
    shutil.copytree(out, tmp_path / "copy")
    (tmp_path / "copy" / "pot2.png").unlink()
    dom = chromium(tmp_path, "--window-size=1400,4000", "--virtual-time-budget=10000",
                   "--dump-dom", (tmp_path / "copy" / "report.html").as_uri()).stdout
    assert dom.count('<span class="missing">thumbnail missing</span>') == 1
    assert dom.count('data-loaded="yes"') == POTS
