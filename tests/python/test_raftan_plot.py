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
    assert [s.label for s in snaps] == ["first frame after t*", "last frame"]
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


def test_not_jammed_still_draws(short_run, tmp_path):
    r = run("plot", short_run.path, "-o", tmp_path / "f")
    assert r.exit_code == 0, r.output
    assert "jamming" in r.stderr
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


# ------------------------------------------------- summaries of incomplete results
def _dark(path, frac_caption=0.04):
    """Non-white pixels of a PNG (bool, rows x columns), with the bottom ``frac_caption``
    of the page (the caption spanning both columns) blanked."""
    a = np.asarray(Image.open(path).convert("L")) < 200
    a[int(a.shape[0] * (1 - frac_caption)):] = False
    return a


def _longest_inner_gap(dark):
    """The longest run of blank rows between the first and the last drawn row, as a
    fraction of the page height."""
    rows = np.nonzero(dark.any(axis=1))[0]
    gaps = np.diff(rows) - 1
    return (gaps.max() if gaps.size else 0) / dark.shape[0]


def check_page(path):
    """Every column of the page is drawn without a blank cell inside it (an empty panel
    slot leaves a blank band), and no text runs off the right edge (the saved page keeps a
    margin of savefig.pad_inches, so a dark pixel in the last columns is a clipped line)."""
    dark = _dark(path)
    half = dark.shape[1] // 2
    for col in (dark[:, :half], dark[:, half:]):
        assert _longest_inner_gap(col) < 0.08, path
    assert not dark[:, -4:].any(), f"{path}: text clipped at the right edge"


@pytest.fixture(scope="module")
def image_run(short_run, tmp_path_factory):
    """raftan image of the not-jammed short run, rendered with an ideal camera (black disks
    on white) at 4 px per d: an image-derived run that did not jam."""
    d = tmp_path_factory.mktemp("image_run")
    r = run("render", short_run.path, "-o", f"{d}/frames/", "--pixel-size", 0.25, "-q")
    assert r.exit_code == 0, r.output
    out = d / "image.h5"
    c = 80 / 0.25
    r = run("image", d / "frames", "-o", out, "--pixel-size", 0.25e-4,
            "--particle-diameter", 1e-4, "--particle-level", 0, "--centre", f"{c},{c}",
            "--t0", 0, "-q")
    assert r.exit_code == 0, r.output
    return out


def test_summary_of_a_run_that_did_not_jam(short_run, tmp_path):
    """No fits: no "fits" legend; the one snapshot beside the profiles, no alpha panel,
    a caption that names only what the snapshot draws (no cracks), a plain y label."""
    r = run("plot", short_run.path, "-o", tmp_path)
    assert r.exit_code == 0                       # not jammed: a result, drawn
    check_page(tmp_path / "summary.png")
    with open_trajectory(short_run.path) as traj:
        res = Analysis().compute(traj)
        snaps = plots.snapshots_of(res, traj)
    fig = Figure()
    ax = fig.add_subplot()
    plots.draw_fronts(ax, res)
    assert not any(res.fits.values()) and ax.get_legend().get_title().get_text() == ""
    plots.draw_profiles(fig, fig.add_subplot(), res)
    assert "max_t" not in fig.axes[-2].get_ylabel()     # no subscript under "max"
    caption = plots.snapshot_caption(snaps)
    assert "disk" in caption and "crack" not in caption
    r = run("plot", short_run.path, "-o", tmp_path / "svg", "--format", "svg")
    svg = (tmp_path / "svg" / "summary.svg").read_text()
    assert "alpha not measured" not in svg and "wide dashes" not in svg


def test_summary_of_an_image_run(image_run, tmp_path):
    """Camera frames: no snapshot panels and no caption about disks, no particle count,
    R_obs in the title with four digits, no blank row."""
    r = run("plot", image_run, "-o", tmp_path)
    assert r.exit_code == 0                       # the short run does not jam: a result
    assert sorted(p.name for p in tmp_path.iterdir()) == ["alpha.png", "fronts.png",
                                                          "profiles.png", "summary.png"]
    check_page(tmp_path / "summary.png")
    r = run("plot", image_run, "-o", tmp_path / "svg", "--format", "svg")
    svg = (tmp_path / "svg" / "summary.svg").read_text()
    assert "disk" not in svg and "particles" not in svg and "\u03c6_init" not in svg
    m = re.search(r"R_obs = ([\d.]+) d", svg)
    assert m and len(m.group(1).replace(".", "")) <= 4, m


def test_t_star_snapshot_is_titled_as_the_frame_after_t_star(crack_results):
    """t* falls between frames: the snapshot's title says which frame it is and gives t*
    beside the frame's own time, which differ."""
    res, traj = crack_results
    snap = plots.snapshots_of(res, traj)[0]
    fig = Figure()
    ax = fig.add_subplot()
    plots.draw_snapshot(ax, snap, res)
    title = ax.get_title()
    assert "first frame after t*" in title and "at t*" not in title
    t_star, t_frame = re.search(r"t\* = ([\d.]+) .*: t = ([\d.]+)", title).groups()
    assert float(t_star) == pytest.approx(res.jamming.t_star, rel=1e-3)
    assert float(t_frame) == pytest.approx(res.time[snap.frame], rel=1e-3)
    assert float(t_frame) >= float(t_star)


def test_fronts_draw_no_R_L_before_the_band_forms(small_jammed):
    """A raftbox run's first frames have no band: the highest phi_theta sits on the inner
    limit of its search and R_L there is the hole's rim, flat near 3.5 d for a decade of t.
    The R_L drawn starts where the band grows: its first five points rise as a power of t
    (d ln R_L / d ln t well above 0), not flat."""
    with open_trajectory(small_jammed) as traj:
        res = Analysis().compute(traj)
    fig = Figure()
    ax = fig.add_subplot()
    plots.draw_fronts(ax, res)
    line = next(ln for ln in ax.get_lines() if ln.get_label().startswith("$R_L$"))
    t, R_L = (np.asarray(a, float) for a in line.get_data())
    assert t.size >= res.n_frames // 2             # the band's whole life is still drawn
    slopes = np.diff(np.log(R_L[:5])) / np.diff(np.log(t[:5]))
    assert np.median(slopes) > 0.2, (t[:5], R_L[:5])


def test_key_numbers_do_not_run_into_their_values(crack_results, tmp_path, monkeypatch):
    """On the summary page the names column ends at least 3 points (half a character)
    before the values column begins."""
    res, traj = crack_results
    drawn = []
    draw = plots.draw_key_numbers
    monkeypatch.setattr(plots, "draw_key_numbers", lambda ax, r: (draw(ax, r), drawn.append(ax)))
    plots.plot_run(res, traj, str(tmp_path), figures=("summary",))
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    ax = drawn[0]
    renderer = FigureCanvasAgg(ax.figure).get_renderer()
    ax.figure.draw(renderer)
    names, values = ax.texts
    gap_pt = (values.get_window_extent(renderer).x0
              - names.get_window_extent(renderer).x1) * 72 / ax.figure.dpi
    assert gap_pt > 3.0, gap_pt
