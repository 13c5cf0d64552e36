"""raftan plot: the five figures, their content, units and bad input."""

import re

import numpy as np
import pytest
from click.testing import CliRunner
from matplotlib.figure import Figure
from PIL import Image

from raftan import plots
from raftan.analysis import Analysis
from raftan.cli import main
from raftan.io import open_trajectory

from raftan_fixtures import CRACKS, crack_run, data_dir, short_run, units_run  # noqa: F401


def run(*args):
    return CliRunner().invoke(main, [str(a) for a in args], terminal_width=200)


@pytest.fixture(scope="module")
def crack_results(crack_run):
    traj = open_trajectory(crack_run.path)
    yield Analysis().compute(traj), traj
    traj.close()


def test_plot_writes_every_figure(crack_run, tmp_path):
    r = run("plot", crack_run.path, "-o", tmp_path / "figs")
    assert r.exit_code == 0, r.output
    for name in plots.FIGURES:
        p = tmp_path / "figs" / f"{name}.png"
        assert str(p) in r.output
        im = Image.open(p)
        assert im.info["dpi"][0] == pytest.approx(300, abs=1)
    w = Image.open(tmp_path / "figs" / "profiles.png").size[0]
    assert 0.8 * 3.4 * 300 < w < 1.1 * 3.4 * 300            # one journal column


def test_svg_text_and_units(units_run, crack_run, tmp_path):
    """Axis labels carry the units: m and s (with prefixes) when the file has physical
    units, d and tau otherwise. SVG keeps text as text, so it can be read back."""
    r = run("plot", units_run.path, "-o", tmp_path / "si", "--format", "svg")
    assert r.exit_code == 0, r.output
    fronts = (tmp_path / "si" / "fronts.svg").read_text()
    assert "[mm]" in fronts and "[ms]" in fronts
    summary = (tmp_path / "si" / "summary.svg").read_text()
    assert re.search(r"\d mm", summary)               # R* and W* also in SI
    r = run("plot", crack_run.path, "-o", tmp_path / "nat", "--format", "pdf")
    assert r.exit_code == 0, r.output
    assert (tmp_path / "nat" / "summary.pdf").read_bytes()[:5] == b"%PDF-"


def test_snapshot_draws_every_crack_and_face(crack_results):
    res, traj = crack_results
    snaps = plots.snapshots_of(res, traj)
    assert [s.label for s in snaps] == ["at t*", "last frame"]
    fig = Figure()
    ax = fig.add_subplot()
    cover, view = plots.draw_snapshot(ax, snaps[-1], res)
    n = CRACKS["n_cracks"]
    numbers = sorted(int(t.get_text()) for t in ax.texts)
    assert numbers == list(range(1, n + 1))
    # R_T, R_L, R_s circles + one outline per crack + two faces per crack.
    assert len(ax.lines) == 3 + n + 2 * n
    assert f"N = {n}" in ax.get_title() and "\u03b1 = 1" in ax.get_title()
    # Every disk is in the raster at its size: covered area = total disk area in view (less
    # the lenses of the relaxed packing's slight overlaps, counted once).
    pos = snaps[-1].positions
    x0, x1, y0, y1 = view.extent
    inside = (pos[:, 0] > x0 + 1) & (pos[:, 0] < x1 - 1) & (pos[:, 1] > y0 + 1) & (pos[:, 1] < y1 - 1)
    edge = ~inside & (pos[:, 0] > x0 - 1) & (pos[:, 0] < x1 + 1) & (pos[:, 1] > y0 - 1) & (pos[:, 1] < y1 + 1)
    area = cover.sum(dtype=np.float64) * view.pixel ** 2
    disk = np.pi / 4
    assert 0.997 * inside.sum() * disk <= area <= (inside.sum() + edge.sum()) * disk


def test_crack_faces_and_outlines_for_drawing(crack_results):
    """The drawn face segments make the angle alpha with the radial line through the tip,
    and each crack's outline surrounds its tip direction."""
    res, _ = crack_results
    for c in res.alpha_result.cracks:
        th = np.radians(c.theta)
        e_r = np.array([np.cos(th), np.sin(th)])
        for f in c.faces:
            d = f.segment[1] - f.segment[0]
            ang = np.degrees(np.arccos(abs(d @ e_r) / np.linalg.norm(d)))
            assert ang == pytest.approx(f.alpha, abs=1e-6)
            assert np.linalg.norm(d) > 2.0                  # spans the face, in d
        ang = np.arctan2(c.outline[:, 1], c.outline[:, 0])
        dev = np.angle(np.exp(1j * (ang - th)))
        assert dev.min() < 0 < dev.max()
        assert np.hypot(*c.outline.T).max() == pytest.approx(c.tip_radius, abs=0.5)


def test_profile_frames_span_the_run():
    t = np.geomspace(1.0, 1000.0, 200)
    idx = plots.profile_frames(t)
    assert idx[0] == 0 and idx[-1] == 199 and 10 <= len(idx) <= 12
    assert np.allclose(np.diff(np.log(t[idx])), np.log(1000.0) / 11, rtol=0.1)
    assert list(plots.profile_frames(t[:5])) == [0, 1, 2, 3, 4]


def test_not_jammed_still_draws_then_exits_2(short_run, tmp_path):
    r = run("plot", short_run.path, "-o", tmp_path / "f")
    assert r.exit_code == 2
    assert "jamming" in r.output.splitlines()[-1]
    assert sorted(p.name for p in (tmp_path / "f").iterdir()) == sorted(
        f"{n}.png" for n in plots.FIGURES)


def test_bad_input(crack_run, tmp_path):
    for args, word in [((tmp_path / "missing.h5", "-o", tmp_path / "x"), "no such file"),
                       ((crack_run.path, "-o", tmp_path / "file" / "sub"), "cannot create"),
                       ((crack_run.path, "-o", tmp_path / "file"), "not a folder"),
                       ((crack_run.path, "-o", tmp_path / "y", "--format", "jpg"), "jpg")]:
        (tmp_path / "file").write_text("x")
        r = run("plot", *args)
        assert r.exit_code == 2, (args, r.output)
        assert isinstance(r.exception, SystemExit)
        assert word in r.output
    assert not (tmp_path / "y").exists()


def test_help():
    r = run("plot", "--help")
    assert r.exit_code == 0
    for opt in ("--output", "--format", "--dr", "--alpha-frame", "--quiet"):
        assert opt in r.output
