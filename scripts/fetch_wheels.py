"""Download the wheels bundled in the Blender extension and list them in the manifest.

scipy, libigl and fast-simplification are fetched for Python 3.11 (the Python of Blender 4.2-4.5)
on every platform the extension supports. numpy is never bundled: Blender
ships its own. The wheels are build outputs kept out of git; the manifest's
`wheels` list is committed, so this script checks (or, with --write-manifest,
rewrites) that it names exactly the files fetched.

Usage: python scripts/fetch_wheels.py [--write-manifest] [--check]
  --check           only compare the manifest with wheels/, download nothing
  --write-manifest  rewrite the manifest's wheel list from wheels/
"""

from __future__ import annotations

import argparse
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
WHEELS = ROOT / "wheels"
MANIFEST = ROOT / "blender_manifest.toml"

# Pinned: the same versions as requirements.txt, so the wheel list is stable.
PACKAGES = ["scipy==1.17.1", "libigl==2.6.3", "fast-simplification==0.2.0"]
PYTHON = "3.11"

# Blender platform -> pip platform tags (the first wheel pip finds wins).
# macOS tags name the newest system accepted; pip also accepts older wheels.
# One arm64 scipy wheel only: Blender keeps one wheel per name and platform.
PLATFORMS = {
    "linux-x64": [
        "manylinux_2_28_x86_64",
        "manylinux_2_27_x86_64",
        "manylinux_2_17_x86_64",
        "manylinux2014_x86_64",
    ],
    "windows-x64": ["win_amd64"],
    "macos-x64": ["macosx_11_0_x86_64"],
    "macos-arm64": ["macosx_12_0_arm64"],
}

# Wheel file-name platform part -> Blender platform.
_WHEEL_PLATFORM = [
    (re.compile(r"manylinux.*x86_64"), "linux-x64"),
    (re.compile(r"win_amd64"), "windows-x64"),
    (re.compile(r"macosx_.*x86_64"), "macos-x64"),
    (re.compile(r"macosx_.*arm64"), "macos-arm64"),
]


def wheel_platform(filename):
    """Blender platform name (e.g. "linux-x64") of a wheel file name, or None."""
    tag = filename.removesuffix(".whl").split("-")[-1]
    for pattern, platform in _WHEEL_PLATFORM:
        if pattern.search(tag):
            return platform
    return None


def wheel_package(filename):
    """Distribution name of a wheel file name, lower case ("scipy")."""
    return filename.split("-", 1)[0].lower()


def download(platform, tags, dest=WHEELS):
    """pip-download the pinned packages for one Blender platform into `dest`."""
    dest.mkdir(exist_ok=True)
    cmd = [sys.executable, "-m", "pip", "download", "--quiet", "--disable-pip-version-check",
           "--no-deps", "--only-binary=:all:", "--python-version", PYTHON,
           "--implementation", "cp", "--abi", "cp" + PYTHON.replace(".", ""), "-d", str(dest)]
    for tag in tags:
        cmd += ["--platform", tag]
    print(f"fetching {', '.join(PACKAGES)} for {platform}")
    subprocess.run(cmd + PACKAGES, check=True)


def fetched_wheels(dest=WHEELS):
    """Sorted names of the wheel files in `dest`."""
    return sorted(p.name for p in dest.glob("*.whl")) if dest.is_dir() else []


def missing_platforms(names):
    """(platform, package) pairs with no wheel among `names`."""
    have = {(wheel_platform(n), wheel_package(n)) for n in names}
    # Wheel file names spell "fast-simplification" as "fast_simplification".
    wanted = [req.split("==")[0].replace("-", "_") for req in PACKAGES]
    return [(platform, name) for platform in PLATFORMS for name in wanted
            if (platform, name) not in have]


def manifest_wheels(text):
    """Wheel file names listed in the manifest text (without the ./wheels/ prefix)."""
    block = re.search(r"^wheels\s*=\s*\[(.*?)\]", text, re.S | re.M)
    if block is None:
        return []
    return [Path(p).name for p in re.findall(r'"([^"]+)"', block.group(1))]


def with_wheels(text, names):
    """The manifest text with its `wheels` list replaced by `names`."""
    body = "".join(f'  "./wheels/{n}",\n' for n in names)
    new = f"wheels = [\n{body}]"
    if re.search(r"^wheels\s*=\s*\[", text, re.M):
        return re.sub(r"^wheels\s*=\s*\[.*?\]", lambda _: new, text, count=1, flags=re.S | re.M)
    # A new list goes before the first table so it stays a top-level key.
    head, sep, tail = text.partition("\n[")
    return f"{head.rstrip()}\n\n{new}\n{sep}{tail}" if sep else f"{text.rstrip()}\n\n{new}\n"


def check(names):
    """Problems (list of str) between the manifest and the wheel files `names`."""
    problems = [f"no {pkg} wheel for {platform}" for platform, pkg in missing_platforms(names)]
    stray = [n for n in names if wheel_package(n) == "numpy"]
    problems += [f"{n}: numpy must not be bundled (Blender ships it)" for n in stray]
    listed = manifest_wheels(MANIFEST.read_text())
    if sorted(listed) != sorted(names):
        only_listed = sorted(set(listed) - set(names))
        only_fetched = sorted(set(names) - set(listed))
        problems.append(
            "the manifest's wheel list differs from wheels/: "
            f"listed but not fetched {only_listed}, fetched but not listed {only_fetched} "
            "(run with --write-manifest after a version change)"
        )
    return problems


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="download nothing, only compare")
    parser.add_argument("--write-manifest", action="store_true",
                        help="rewrite the manifest's wheel list from wheels/")
    args = parser.parse_args(argv)
    if not args.check:
        have = fetched_wheels()
        for platform, tags in PLATFORMS.items():
            if any(p == platform for p, _ in missing_platforms(have)):
                download(platform, tags)
    names = fetched_wheels()
    if args.write_manifest:
        MANIFEST.write_text(with_wheels(MANIFEST.read_text(), names))
        print(f"wrote {len(names)} wheels into {MANIFEST.name}")
    problems = check(names)
    for problem in problems:
        print("error:", problem, file=sys.stderr)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
