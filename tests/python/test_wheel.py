"""The raftbox wheel (docs/install.md): built once per session by `make wheel` (pip's isolated
build of pyproject.toml, then auditwheel), its contents checked, then installed into a fresh
venv outside the checkout and used from there with the checkout's .venv and ./raftbox out of
reach: raftbox on params/quick.ini, raftan analyze, a two-point raftan sweep. The figures
(wheel size, build, repair and install seconds) are printed (make test-python shows them)."""
from __future__ import annotations

import importlib.util
import json
import os
import re
import shutil
import stat
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import h5py
import pytest

from raftan import build_info
from raftan.sweep.file import SweepError, find_raftbox

ROOT = Path(__file__).resolve().parents[2]
VENV_BIN = Path(sys.executable).parent
# What every Linux has by the manylinux policy; anything else the executable needs must be
# carried in raftbox.libs.
SYSTEM_LIBS = {"libc.so.6", "libm.so.6", "libz.so.1", "ld-linux-x86-64.so.2", "libpthread.so.0",
               "libdl.so.2"}


def _tools_missing() -> str | None:
    """Why the wheel cannot be built here, or None: the build tools of tests/requirements.txt."""
    for module in ("build", "auditwheel"):
        if importlib.util.find_spec(module) is None:
            return module
    return None if (VENV_BIN / "patchelf").exists() or shutil.which("patchelf") else "patchelf"


def _git_describe() -> str:
    out = subprocess.run(["git", "describe", "--always", "--dirty", "--abbrev=12"],
                         capture_output=True, text=True, cwd=ROOT)
    return out.stdout.strip() if out.returncode == 0 else "unknown"


@pytest.fixture(scope="module")
def wheel(tmp_path_factory) -> dict:
    """`make wheel` into a temporary folder (once per session): the repaired wheel's path and
    the seconds it took."""
    missing = _tools_missing()
    if missing:
        # make venv installs them (tests/requirements.txt); try once, skip if pip cannot.
        got = subprocess.run([sys.executable, "-m", "pip", "install", "-q", "-r",
                              str(ROOT / "tests" / "requirements.txt")], capture_output=True,
                             text=True, timeout=600)
        if got.returncode != 0 or _tools_missing():
            pytest.skip(f"cannot install the wheel's build tools ({missing}): "
                        f"{(got.stderr.strip().splitlines() or ['pip failed'])[-1]}")
    dist = tmp_path_factory.mktemp("dist")
    started = time.monotonic()
    made = subprocess.run(["make", "--no-print-directory", "wheel", f"WHEEL_DIR={dist}"],
                          cwd=ROOT, capture_output=True, text=True, timeout=1200)
    seconds = time.monotonic() - started
    assert made.returncode == 0, made.stdout[-3000:] + made.stderr[-3000:]
    wheels = list(dist.glob("raftbox-*-manylinux_*.whl"))
    assert len(wheels) == 1, sorted(p.name for p in dist.iterdir())
    return {"path": wheels[0], "build_s": seconds}


@pytest.fixture(scope="module")
def installed(wheel, tmp_path_factory) -> dict:
    """The wheel pip-installed into a fresh venv outside the checkout; the environment to run
    it in: PATH with the venv's bin and the system's, not the checkout's .venv nor ./raftbox."""
    where = tmp_path_factory.mktemp("installed")
    assert ROOT not in where.parents
    venv = where / "venv"
    # As a user would: the venv's own pip (the one Python bundles, older than .venv's).
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    started = time.monotonic()
    got = subprocess.run([str(venv / "bin" / "pip"), "install", "-q", str(wheel["path"])],
                         capture_output=True, text=True, timeout=1200)
    seconds = time.monotonic() - started
    assert got.returncode == 0, got.stderr[-3000:]
    env = {k: v for k, v in os.environ.items()
           if k not in ("VIRTUAL_ENV", "PYTHONPATH", "PYTHONHOME")}
    env["PATH"] = os.pathsep.join([str(venv / "bin"), "/usr/bin", "/bin"])
    cwd = where / "work"
    cwd.mkdir()
    shutil.copy(ROOT / "params" / "quick.ini", cwd)
    size_mb = wheel["path"].stat().st_size / 1e6
    print(f"\nwheel {wheel['path'].name}: {size_mb:.1f} MB; make wheel {wheel['build_s']:.1f} s; "
          f"pip install into a fresh venv {seconds:.1f} s")
    return {"venv": venv, "env": env, "cwd": cwd}


def run(installed: dict, *cmd: str, env: dict | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(list(cmd), cwd=installed["cwd"], env=env or installed["env"],
                          capture_output=True, text=True, timeout=600)


def licence_table() -> dict[str, list[str]]:
    """licenses/README.md's table: library name -> its licence files."""
    table = {}
    text = (ROOT / "licenses" / "README.md").read_text()
    for libs, files in re.findall(r"^\| (`[^|]*) \|[^|]*\|[^|]*\| ([^|]*) \|$", text, flags=re.M):
        for lib in re.findall(r"`([^`]+)`", libs):
            table[lib] = [f.strip() for f in files.split(",")]
    return table


def test_licence_table_parser_sees_every_row():
    table = licence_table()
    assert table["libgsl"] == table["libgslcblas"] == ["GSL.txt", "GPL-3.0.txt"]
    assert set(table) == {"libgsl", "libgslcblas", "libinih", "libsz", "libaec", "libhdf5",
                          "libbox2d"}


def test_wheel_contents(wheel, tmp_path):
    """The executable, the libraries carried (each with its licence), the licences in the
    metadata, the build record; nothing outside raftbox.libs but what every Linux has."""
    with zipfile.ZipFile(wheel["path"]) as z:
        names = z.namelist()
        exe = z.getinfo("raftan/_bin/raftbox")
        assert stat.S_IMODE(exe.external_attr >> 16) & 0o111
        assert z.read(exe).startswith(b"\x7fELF")
        assert json.loads(z.read("raftan/_build.json")) == {"build": _git_describe()}
        dist_info = next(n.split("/")[0] for n in names if n.endswith(".dist-info/METADATA"))
        metadata = z.read(f"{dist_info}/METADATA").decode()
        entry_points = z.read(f"{dist_info}/entry_points.txt").decode()
        z.extract(exe, tmp_path)
    assert "License-Expression: GPL-3.0-or-later AND MIT" in metadata
    assert "raftbox = raftan._raftbox:main" in entry_points and "raftan = raftan.cli:main" in entry_points
    licences = {n.rsplit("/", 1)[1] for n in names if n.startswith(f"{dist_info}/licenses/")}
    assert {"LICENSE", "README.md"} <= licences
    for name in licences:
        assert f"License-File: {'LICENSE' if name == 'LICENSE' else 'licenses/' + name}" in metadata
    carried = sorted(n.split("/", 1)[1] for n in names if n.startswith("raftbox.libs/") and n[-1] != "/")
    # auditwheel's names: libgsl-<8 hex>.so.27.0.0
    stems = {re.match(r"(lib[\w+]+?)-[0-9a-f]{8}\.so", lib).group(1) for lib in carried}
    assert {"libgsl", "libgslcblas", "libinih"} <= stems, carried
    table = licence_table()
    for lib in stems | {"libhdf5", "libbox2d"}:  # carried, and linked statically
        assert lib in table, f"{lib} is in the wheel but not in licenses/README.md"
        assert set(table[lib]) <= licences, (lib, table[lib])
    needed = subprocess.run([str(VENV_BIN / "patchelf"), "--print-needed",
                             str(tmp_path / "raftan" / "_bin" / "raftbox")],
                            capture_output=True, text=True, check=True).stdout.split()
    outside = [lib for lib in needed if lib not in SYSTEM_LIBS and lib not in carried]
    assert not outside, f"needed but neither carried nor on every Linux: {outside}"
    assert not any("hdf5" in lib or "curl" in lib for lib in needed)  # HDF5 static, no S3 driver


def test_installed_wheel_runs_outside_the_checkout(installed):
    """raftbox and raftan of the installed wheel, from a folder outside the checkout."""
    venv, cwd = installed["venv"], installed["cwd"]
    assert shutil.which("raftbox", path=installed["env"]["PATH"]) == str(venv / "bin" / "raftbox")
    version = run(installed, "raftbox", "--version")
    assert version.returncode == 0, version.stderr
    first, *engines = version.stdout.splitlines()
    assert first.endswith(f"(build {_git_describe()}, wheel)")
    # The Box2D the checkout's raftbox is built against.
    ours = subprocess.run([str(ROOT / "raftbox"), "--version"], capture_output=True, text=True)
    if ours.returncode == 0:
        assert engines == ours.stdout.splitlines()[1:]
    # The carried libraries, not the system's, are the ones loaded.
    site = next(venv.glob("lib/python3*/site-packages"))
    ldd = subprocess.run(["ldd", str(site / "raftan" / "_bin" / "raftbox")], capture_output=True,
                         text=True, check=True).stdout
    loaded = dict(re.findall(r"^\s*(\S+) => (\S+)", ldd, flags=re.M))
    for lib in ("libgsl", "libgslcblas", "libinih"):
        assert any(name.startswith(lib + "-") for name in loaded), ldd
    # Everything else the loader resolves, the carried libraries' own needs included, is what
    # every Linux has: so the -dev and runtime packages of this machine play no part.
    foreign = [name for name, path in loaded.items() if name not in SYSTEM_LIBS
               and Path(path).resolve().parent != site / "raftbox.libs"]
    assert not foreign, ldd

    started = time.monotonic()
    sim = run(installed, "raftbox", "quick.ini", "--set", "system.radius=25", "--threads", "2",
              "-o", "q.h5", "--quiet")
    print(f"\nraftbox quick.ini at R_sys = 25 d: {time.monotonic() - started:.1f} s")
    assert sim.returncode == 0, sim.stderr
    with h5py.File(cwd / "q.h5", "r") as f:
        assert f["parameters"].attrs["raftbox_build_kind"] == "wheel"
        assert f["parameters"].attrs["raftbox_build"] == _git_describe()

    info = run(installed, "raftan", "info", "--json")
    assert info.returncode == 0, info.stderr
    d = json.loads(info.stdout)
    assert d["raftan"]["kind"] == "wheel" and d["raftan"]["build"] == _git_describe()
    assert d["raftan"]["path"].startswith(str(site))
    assert d["raftbox"]["path"] == str(site / "raftan" / "_bin" / "raftbox")
    assert d["raftbox"]["found_as"] == "the wheel's"
    assert d["raftbox"]["version"].endswith(", wheel)")

    analysis = run(installed, "raftan", "analyze", "q.h5", "--json", "q.json", "--quiet")
    assert analysis.returncode == 0, analysis.stderr
    params = json.loads((cwd / "q.json").read_text())["parameters"]
    assert params["raftbox_build_kind"] == "wheel" and params["R_sys"] == 25


def test_installed_raftan_sweeps_with_its_own_raftbox(installed):
    """A two-point sweep runs the environment's raftbox, before a raftbox earlier on PATH."""
    cwd = installed["cwd"]
    decoy = cwd / "decoy"
    decoy.mkdir()
    (decoy / "raftbox").write_text("#!/bin/sh\necho decoy raftbox >&2\nexit 1\n")
    (decoy / "raftbox").chmod(0o755)
    env = dict(installed["env"], PATH=f"{decoy}{os.pathsep}{installed['env']['PATH']}")
    (cwd / "two.toml").write_text('base = "quick.ini"\n[grid]\nsystem.seed = [1, 2]\n'
                                  '[set]\nsystem.radius = 20\nrun.frames = 12\n')
    started = time.monotonic()
    sweep = run(installed, "raftan", "sweep", "two.toml", "-o", "sweep", "--workers", "1",
                env=env)
    print(f"\nraftan sweep, two points: {time.monotonic() - started:.1f} s")
    assert sweep.returncode == 0, sweep.stdout[-2000:] + sweep.stderr[-2000:]
    assert "decoy" not in sweep.stderr
    rows = (cwd / "sweep" / "results.csv").read_text().splitlines()
    assert len(rows) == 3, rows
    trajectories = sorted((cwd / "sweep").rglob("*.h5"))
    assert len(trajectories) == 2
    for path in trajectories:
        with h5py.File(path, "r") as f:
            assert f["parameters"].attrs["raftbox_build_kind"] == "wheel"


def test_user_install_without_a_venv(wheel, tmp_path):
    """`pip install --user`, as on a cluster without root and without venv: the base Python
    of this venv, into a user base of its own (PYTHONUSERBASE), runs the wheel's raftbox, whose
    carried libraries are found from the user site-packages too, and raftan finds it."""
    base = sys._base_executable
    user = tmp_path / "user"
    env = {k: v for k, v in os.environ.items()
           if k not in ("VIRTUAL_ENV", "PYTHONPATH", "PYTHONHOME")}
    env.update(PYTHONUSERBASE=str(user),
               PATH=os.pathsep.join([str(user / "bin"), "/usr/bin", "/bin"]))
    stdlib = subprocess.run([base, "-c", "import sysconfig; print(sysconfig.get_path('stdlib'))"],
                            capture_output=True, text=True, check=True).stdout.strip()
    # A Debian-like system Python refuses --user installs (PEP 668) unless told; the target
    # is this test's own user base, so nothing of the system's changes.
    managed = ["--break-system-packages"] if (Path(stdlib) / "EXTERNALLY-MANAGED").exists() else []
    started = time.monotonic()
    # This venv's pip acting on the base Python (--python), which may have no pip of its own.
    got = subprocess.run([sys.executable, "-m", "pip", "--python", base, "install", "-q", "--user",
                          *managed, str(wheel["path"])],
                         capture_output=True, text=True, env=env, timeout=1200)
    print(f"\npip install --user: {time.monotonic() - started:.1f} s")
    assert got.returncode == 0, got.stderr[-3000:]
    cwd = tmp_path / "work"
    cwd.mkdir()
    sim = subprocess.run([str(user / "bin" / "raftbox"), str(ROOT / "params" / "quick.ini"),
                          "--set", "system.radius=10", "--set", "run.frames=3", "-o", "u.h5",
                          "--quiet"], cwd=cwd, env=env, capture_output=True, text=True, timeout=600)
    assert sim.returncode == 0, sim.stderr
    info = subprocess.run([str(user / "bin" / "raftan"), "info", "--json"], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=600)
    assert info.returncode == 0, info.stderr
    d = json.loads(info.stdout)
    assert d["raftan"]["kind"] == "wheel" and d["raftan"]["path"].startswith(str(user))
    assert d["raftbox"]["found_as"] == "the wheel's" and d["raftbox"]["path"].startswith(str(user))


def test_missing_build_packages_are_named_in_one_line(tmp_path):
    """pip's build without pkg-config (so without the -dev packages' .pc files either) stops at
    one line naming what to install."""
    bare = tmp_path / "bin"
    bare.mkdir()
    for tool in ("cc", "make", "git", "sh"):
        os.symlink(shutil.which(tool), bare / tool)
    env = {k: v for k, v in os.environ.items() if k != "CC"}
    env["PATH"] = str(bare)
    got = subprocess.run([sys.executable, "-m", "build", "--wheel", "-o", str(tmp_path / "out"),
                          str(ROOT)], capture_output=True, text=True, env=env, timeout=600)
    assert got.returncode != 0
    lines = [ln for ln in (got.stdout + got.stderr).splitlines() if "raftbox: cannot build" in ln]
    assert lines == ["raftbox: cannot build: missing pkg-config, libgsl-dev, libhdf5-dev, "
                     "libinih-dev (Debian/Ubuntu package names; "
                     "docs/install.md#building-from-source)"], got.stdout[-2000:] + got.stderr[-2000:]
    assert not list(tmp_path.rglob("*.whl"))


def test_pip_names_a_missing_dev_package(tmp_path):
    """pip's build from the source tree (`pip wheel`, the build `pip install .` runs, without
    installing anything here) where pkg-config sees GSL and HDF5 but not inih: the one line
    names libinih-dev alone, in pip's output."""
    pc = tmp_path / "pkgconfig"
    pc.mkdir()
    for module in ("gsl", "hdf5"):
        found = subprocess.run(["pkg-config", "--path", module], capture_output=True, text=True,
                               check=True).stdout.strip()
        shutil.copy(found, pc)
    env = dict(os.environ, PKG_CONFIG_LIBDIR=str(pc))
    got = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "-w",
                          str(tmp_path / "out"), str(ROOT)], capture_output=True, text=True,
                         env=env, timeout=600)
    assert got.returncode != 0
    lines = [ln.strip() for ln in (got.stdout + got.stderr).splitlines()
             if "raftbox: cannot build" in ln]
    assert lines == ["raftbox: cannot build: missing libinih-dev (Debian/Ubuntu package names; "
                     "docs/install.md#building-from-source)"], got.stdout[-2000:] + got.stderr[-2000:]
    assert not list(tmp_path.rglob("*.whl"))


def test_raftbox_search_order(tmp_path, monkeypatch):
    """--raftbox, then the wheel's own executable (only in a wheel's raftan), then the
    checkout's, then PATH's; none: one error naming where it looked."""
    def executable(path: Path) -> Path:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text("#!/bin/sh\n")
        path.chmod(0o755)
        return path

    package, checkout, on_path = tmp_path / "raftan", tmp_path / "checkout", tmp_path / "path"
    monkeypatch.setattr(build_info, "_RECORD", package / "_build.json")
    monkeypatch.setattr(build_info, "WHEEL_RAFTBOX", package / "_bin" / "raftbox")
    monkeypatch.setattr(build_info, "_CHECKOUT", checkout)
    monkeypatch.setenv("PATH", str(on_path))
    with pytest.raises(SweepError, match=r"raftbox not found \(not at [^,]*checkout/raftbox nor on PATH"):
        find_raftbox(None)
    given = str(executable(tmp_path / "given"))
    assert find_raftbox(given) == given
    executable(on_path / "raftbox")
    assert find_raftbox(None) == str(on_path / "raftbox")
    executable(checkout / "raftbox")
    assert find_raftbox(None) == str(checkout / "raftbox")
    # A _bin/raftbox without the wheel's record is not the wheel's.
    executable(package / "_bin" / "raftbox")
    assert find_raftbox(None) == str(checkout / "raftbox")
    (package / "_build.json").write_text('{"build": "x"}\n')
    assert find_raftbox(None) == str(package / "_bin" / "raftbox")
    assert find_raftbox(given) == given
    with pytest.raises(SweepError, match="--raftbox .*: not an executable file"):
        find_raftbox(str(tmp_path / "none"))
