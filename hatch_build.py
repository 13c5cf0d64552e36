"""The raftbox wheel's build hooks (pyproject.toml; docs/install.md#building-the-wheel).

RaftanMetadata gives the wheel raftan's dependencies from pyanalysis/pyproject.toml, so that
they are listed once. RaftboxBuild compiles raftbox with the Makefile, as `make` does, in a
copy of csrc/ (the checkout's build/ and ./raftbox stay the developer's), against the Box2D of
the pyb2d3 wheel in the build environment, with HDF5 from its static archive (Makefile,
HDF5_LINK), and puts it in the wheel as raftan/_bin/raftbox with the build record
raftan/_build.json. Carrying the shared libraries is auditwheel's step (make wheel).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import sysconfig
import tempfile
from importlib.metadata import PackageNotFoundError, distribution
from pathlib import Path

from hatchling.builders.hooks.plugin.interface import BuildHookInterface
from hatchling.metadata.plugin.interface import MetadataHookInterface

# tomli on an older Python (hatchling depends on it there), so that the metadata, and with it
# pip's one-line refusal of a Python older than raftan's requires-python, can be made at all.
if sys.version_info >= (3, 11):
    import tomllib
else:
    import tomli as tomllib

# What the build needs, as (command or pkg-config module, Debian/Ubuntu package).
TOOLS = (("make", "make"), ("pkg-config", "pkg-config"))
MODULES = (("gsl", "libgsl-dev"), ("hdf5", "libhdf5-dev"), ("inih", "libinih-dev"))


class RaftanMetadata(MetadataHookInterface):
    def update(self, metadata: dict) -> None:
        raftan = tomllib.loads((Path(self.root) / "pyanalysis" / "pyproject.toml").read_text())
        for key in ("dependencies", "optional-dependencies", "requires-python"):
            metadata[key] = raftan["project"][key]


def missing_packages() -> list[str]:
    """The Debian/Ubuntu packages the build lacks, in the order the build needs them."""
    cc = os.environ.get("CC", "cc")
    missing = [] if shutil.which(cc) else ["gcc"]
    missing += [package for tool, package in TOOLS if not shutil.which(tool)]
    if not shutil.which("pkg-config"):
        return missing + [package for _, package in MODULES]
    for module, package in MODULES:
        if subprocess.run(["pkg-config", "--exists", module]).returncode != 0:
            missing.append(package)
        elif module == "hdf5" and not hdf5_archive(cc):
            missing.append(f"{package} (its static libhdf5.a; Fedora: hdf5-static)")
    return missing


def hdf5_archive(cc: str) -> bool:
    """Whether the linker finds libhdf5.a, in HDF5's -L folders or the compiler's own."""
    flags = subprocess.run(["pkg-config", "--libs-only-L", "hdf5"], capture_output=True,
                           text=True).stdout.split()
    if any((Path(flag[2:]) / "libhdf5.a").is_file() for flag in flags if flag.startswith("-L")):
        return True
    found = subprocess.run([cc, "-print-file-name=libhdf5.a"], capture_output=True,
                           text=True).stdout.strip()
    return os.path.isabs(found)


def box2d_site() -> Path:
    """The site-packages folder into which pip installed pyb2d3 (the build requirement), which
    holds include/box2d and lib64/libbox2d.a."""
    try:
        archive = Path(distribution("pyb2d3").locate_file("lib64/libbox2d.a"))
    except PackageNotFoundError:
        raise SystemExit("raftbox: cannot build: pyb2d3 is not installed in the build "
                         "environment (pyproject.toml's build-system.requires)") from None
    if not archive.is_file():
        raise SystemExit(f"raftbox: cannot build: pyb2d3 has no {archive}")
    return archive.parents[1]


def build_id(root: Path) -> str:
    """The commit as the Makefile names it for a checkout (git describe); "unknown" outside
    git (an sdist)."""
    try:
        out = subprocess.run(["git", "describe", "--always", "--dirty", "--abbrev=12"],
                             capture_output=True, text=True, cwd=root)
    except OSError:
        return "unknown"
    return out.stdout.strip() if out.returncode == 0 else "unknown"


class RaftboxBuild(BuildHookInterface):
    def initialize(self, version: str, build_data: dict) -> None:
        if version == "editable":
            raise SystemExit("raftbox: pip install -e is not supported: developers build with "
                             "make (README), users pip install . or the wheel (docs/install.md)")
        missing = missing_packages()
        if missing:
            raise SystemExit(f"raftbox: cannot build: missing {', '.join(missing)} (Debian/Ubuntu "
                             f"package names; docs/install.md#building-from-source)")
        root = Path(self.root)
        self.work = Path(tempfile.mkdtemp(prefix="raftbox-wheel-"))
        shutil.copytree(root / "csrc", self.work / "csrc")
        shutil.copy2(root / "Makefile", self.work)
        build = build_id(root)
        subprocess.run(["make", "-C", str(self.work), f"-j{os.cpu_count() or 1}", "raftbox",
                        "RB_BUILD_KIND=wheel", f"RB_BUILD_ID={build}",
                        f"BOX2D_SITE={box2d_site()}", "HDF5_LINK=static"], check=True)
        record = self.work / "_build.json"
        record.write_text(json.dumps({"build": build}) + "\n")
        build_data["force_include"][str(self.work / "raftbox")] = "raftan/_bin/raftbox"
        build_data["force_include"][str(record)] = "raftan/_build.json"
        # An executable, not an extension module: any Python 3, this platform (auditwheel
        # then names the glibc it needs, manylinux_2_X).
        build_data["pure_python"] = False
        build_data["tag"] = "py3-none-" + sysconfig.get_platform().replace("-", "_").replace(".", "_")

    def finalize(self, version: str, build_data: dict, artifact_path: str) -> None:
        shutil.rmtree(self.work, ignore_errors=True)
