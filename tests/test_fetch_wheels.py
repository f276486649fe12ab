"""The bundled-wheel list: platform recognition, manifest rewriting, the committed list."""

import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "scripts"))

import fetch_wheels  # noqa: E402


def test_wheel_platform_and_package_from_file_names():
    cases = {
        "scipy-1.17.1-cp311-cp311-manylinux_2_27_x86_64.manylinux_2_28_x86_64.whl": "linux-x64",
        "scipy-1.17.1-cp311-cp311-win_amd64.whl": "windows-x64",
        "libigl-2.6.3-cp311-cp311-macosx_10_15_x86_64.whl": "macos-x64",
        "libigl-2.6.3-cp311-cp311-macosx_11_0_arm64.whl": "macos-arm64",
        "foo-1.0-py3-none-any.whl": None,
    }
    for name, platform in cases.items():
        assert fetch_wheels.wheel_platform(name) == platform
    assert fetch_wheels.wheel_package("libigl-2.6.3-cp311-cp311-win_amd64.whl") == "libigl"


def test_missing_platforms_names_each_gap():
    names = ["scipy-1.17.1-cp311-cp311-win_amd64.whl", "libigl-2.6.3-cp311-cp311-win_amd64.whl"]
    missing = fetch_wheels.missing_platforms(names)
    assert ("windows-x64", "scipy") not in missing
    assert ("linux-x64", "scipy") in missing and ("macos-arm64", "libigl") in missing
    assert ("windows-x64", "fast_simplification") in missing
    # 4 platforms x 3 packages, less the two windows wheels present.
    assert len(missing) == 10


def test_with_wheels_rewrites_only_the_wheel_list():
    text = 'id = "axisym"\nwheels = [\n  "./wheels/old.whl",\n]\n\n[build]\npaths = ["a"]\n'
    new = fetch_wheels.with_wheels(text, ["a.whl", "b.whl"])
    data = tomllib.loads(new)
    assert data["wheels"] == ["./wheels/a.whl", "./wheels/b.whl"]
    assert data["id"] == "axisym" and data["build"] == {"paths": ["a"]}
    assert fetch_wheels.manifest_wheels(new) == ["a.whl", "b.whl"]
    added = tomllib.loads(fetch_wheels.with_wheels('id = "x"\n\n[build]\npaths = []\n', ["c.whl"]))
    assert added["wheels"] == ["./wheels/c.whl"] and added["build"] == {"paths": []}


def test_committed_manifest_lists_the_pinned_wheels_for_every_platform():
    manifest = tomllib.loads((ROOT / "blender_manifest.toml").read_text())
    names = [Path(w).name for w in manifest["wheels"]]
    assert fetch_wheels.missing_platforms(names) == []
    assert len(names) == len(fetch_wheels.PLATFORMS) * len(fetch_wheels.PACKAGES)
    pins = {name.replace("-", "_"): version
            for name, version in (req.split("==") for req in fetch_wheels.PACKAGES)}
    for name in names:
        package, version = name.split("-")[:2]
        assert pins[package] == version and "cp311" in name
    requirements = (ROOT / "requirements.txt").read_text()
    for req in fetch_wheels.PACKAGES:
        assert req in requirements  # the bundled versions are the tested ones
    assert sorted(manifest["platforms"]) == sorted(fetch_wheels.PLATFORMS)
    assert manifest["blender_version_max"] == "5.0.0"  # cp311 wheels: Blender 4.2-4.5
