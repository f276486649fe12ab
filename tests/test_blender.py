"""The Blender extension as users get it: the built zips, and the add-on in real Blender.

The real-Blender checks live in tests/blender/run_blender_tests.py (they also run
under a Blender binary); here they run in a subprocess with a timeout, so that a
hanging Blender cannot block the suite.
"""

import importlib.util
import os
import signal
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(ROOT / "scripts"), str(ROOT / "tests" / "blender")]

import fetch_wheels  # noqa: E402
import run_blender_tests  # noqa: E402

if importlib.util.find_spec("bpy") is None:
    pytest.skip("Blender as a Python module is not installed (scripts/setup.sh --dev)",
                allow_module_level=True)

ZIP_PLATFORMS = {"linux_x64": "linux-x64", "windows_x64": "windows-x64",
                 "macos_x64": "macos-x64", "macos_arm64": "macos-arm64"}
FORBIDDEN = ("tests/", "benchmarks/", "scripts/", "docs/", "samples/", "__pycache__", ".pyc",
             ".pytest_cache", ".ruff_cache", ".git", ".venv", "dist/")


@pytest.fixture(scope="module")
def built_zips(tmp_path_factory):
    out = tmp_path_factory.mktemp("dist")
    subprocess.run([sys.executable, str(ROOT / "scripts" / "build_extension.py"),
                    "--output-dir", str(out)], check=True, timeout=600)
    return {path.stem.split("-")[-1]: path for path in out.glob("axisym-*.zip")}


def test_one_zip_per_platform(built_zips):
    assert set(built_zips) == set(ZIP_PLATFORMS)


@pytest.mark.parametrize("suffix", sorted(ZIP_PLATFORMS))
def test_zip_holds_its_platforms_wheels_and_no_development_files(built_zips, suffix):
    names = zipfile.ZipFile(built_zips[suffix]).namelist()
    wheels = [Path(n).name for n in names if n.startswith("wheels/")]
    packages = sorted(fetch_wheels.wheel_package(w) for w in wheels)
    assert packages == ["fast_simplification", "libigl", "scipy"]
    assert {fetch_wheels.wheel_platform(w) for w in wheels} == {ZIP_PLATFORMS[suffix]}
    for required in ("blender_manifest.toml", "__init__.py", "axisym_addon/operators.py",
                     "core/detect.py", "core/support.py", "core/repair.py", "core/nicp.py",
                     "core/profile.py", "core/piece.py"):
        assert required in names
    bad = [n for n in names if any(part in n for part in FORBIDDEN) or
           Path(n).name.startswith(".")]
    assert bad == []


def test_extension_in_real_blender(built_zips):
    script = ROOT / "tests" / "blender" / "run_blender_tests.py"
    zip_path = built_zips[run_blender_tests.platform_suffix()]
    # A session of its own, so that a timeout also ends the Blender the script starts.
    run = subprocess.Popen([sys.executable, str(script), "--zip", str(zip_path)],
                           stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                           start_new_session=True)
    try:
        output, _ = run.communicate(timeout=300)
    except subprocess.TimeoutExpired:
        os.killpg(run.pid, signal.SIGKILL)
        output, _ = run.communicate()
        pytest.fail("Blender did not finish within 300 s:\n" + output[-3000:])
    print(output[-5000:])
    assert run.returncode == 0, output[-5000:]
    assert f"{len(run_blender_tests.TESTS)} checks, 0 failed" in output
