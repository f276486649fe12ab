"""The Blender extension as users get it: the built zips, run in real Blender releases.

Each release of versions.toml marked `ci` (the oldest and the newest) runs every check
of tests/blender/run_blender_tests.py on the built zip, in an environment holding only
Blender as a module and the numpy that release bundles (scripts/blender_envs.py), so
scipy, libigl and the rest come from the zip's own wheels: a wheel that does not fit
that Blender fails here. The check script runs in a subprocess with a timeout, so that a
hanging Blender cannot block the suite. scripts/blender_matrix.py runs every release.
"""

import importlib.util
import sys
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path[:0] = [str(ROOT / "scripts"), str(ROOT / "tests" / "blender")]

import blender_envs  # noqa: E402
import fetch_wheels  # noqa: E402
import run_blender_tests  # noqa: E402
import versions  # noqa: E402

if importlib.util.find_spec("bpy") is None:
    # The build validates with Blender's own extension tool, which ships inside bpy.
    pytest.skip("Blender as a Python module is not installed (scripts/setup.sh --dev)",
                allow_module_level=True)

ZIP_PLATFORMS = {"linux_x64": "linux-x64", "windows_x64": "windows-x64",
                 "macos_x64": "macos-x64", "macos_arm64": "macos-arm64"}
FORBIDDEN = ("tests/", "benchmarks/", "scripts/", "devtools/", "docs/", "samples/",
             "__pycache__", ".pyc", ".pytest_cache", ".ruff_cache", ".git", ".venv", ".cache",
             "dist/", "versions.toml")
# Command-line modules: the add-on never imports them, so the zip leaves them out.
COMMAND_LINE_ONLY = ("core/__main__.py", "core/cli.py", "core/batch.py", "core/report.py",
                     "core/thumbnail.py", "core/measure_cli.py", "core/measure_drawing.py")
CHECK_TIMEOUT = 600  # seconds for all checks in one Blender (about 60 s on 2 shared cores)
ENV_TIMEOUT = 1800  # making an environment downloads bpy (about 400 MB) the first time


@pytest.fixture(scope="module")
def built_zips(tmp_path_factory):
    import subprocess

    out = tmp_path_factory.mktemp("dist")
    subprocess.run([sys.executable, str(ROOT / "scripts" / "build_extension.py"),
                    "--output-dir", str(out)], check=True, timeout=900)
    return {path.stem.split("-")[-1]: path for path in out.glob("axisym-*.zip")}


def test_one_zip_per_platform(built_zips):
    assert set(built_zips) == set(ZIP_PLATFORMS)


@pytest.mark.parametrize("suffix", sorted(ZIP_PLATFORMS))
def test_zip_holds_its_platforms_wheels_for_every_python_and_no_development_files(
        built_zips, suffix):
    names = zipfile.ZipFile(built_zips[suffix]).namelist()
    wheels = [Path(n).name for n in names if n.startswith("wheels/")]
    assert {fetch_wheels.wheel_platform(w) for w in wheels} == {ZIP_PLATFORMS[suffix]}
    for python in versions.pythons():
        served = sorted((fetch_wheels.wheel_package(w), fetch_wheels.wheel_version(w))
                        for w in wheels if fetch_wheels.wheel_serves(w, python))
        # Exactly the pinned packages, once each: Blender keeps one wheel per name.
        assert served == sorted(map(versions.pin, versions.bundled(python))), python
    for required in ("blender_manifest.toml", "__init__.py", "axisym_addon/operators.py",
                     "core/detect.py", "core/support.py", "core/repair.py", "core/nicp.py",
                     "core/profile.py", "core/piece.py", "core/profile_svg.py",
                     "core/command.py", "LICENSE"):
        assert required in names
    assert [n for n in names if n in COMMAND_LINE_ONLY] == []
    bad = [n for n in names if any(part in n for part in FORBIDDEN) or
           Path(n).name.startswith(".")]
    assert bad == []


@pytest.mark.parametrize("release", versions.blender_releases(ci_only=True),
                         ids=lambda r: f"blender-{r.version}")
def test_extension_in_real_blender_with_only_its_bundled_wheels(built_zips, release):
    try:
        python = blender_envs.ensure(release, timeout=ENV_TIMEOUT)
    except blender_envs.BlenderEnvError as err:
        pytest.fail(str(err))
    assert blender_envs.foreign_modules(python) == []
    zip_path = built_zips[run_blender_tests.platform_suffix()]
    script = ROOT / "tests" / "blender" / "run_blender_tests.py"
    code, output = blender_envs.run(python, [script, "--zip", zip_path], CHECK_TIMEOUT)
    print(output[-5000:])
    if code is None:
        pytest.fail(f"Blender {release.version} did not finish within {CHECK_TIMEOUT} s:\n"
                    + output[-3000:])
    assert code == 0, output[-5000:]
    assert f"{len(run_blender_tests.TESTS)} checks, 0 failed" in output
