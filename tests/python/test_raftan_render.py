"""raftan render: snapshots, movies and camera-like frames on tiny synthetic trajectories."""

import json
import shutil

import numpy as np
import pytest
import tifffile
from click.testing import CliRunner
from PIL import Image

from raftan import render as R
from raftan.cli import main

from raftan_fixtures import (crack_run, data_dir, one_line_error, ramp_run,  # noqa: F401
                             uniform_file)

HAVE_FFMPEG = shutil.which("ffmpeg") is not None


def run(*args):
    return CliRunner().invoke(main, [str(a) for a in args], terminal_width=200)


def grey(path):
    return np.asarray(Image.open(path).convert("L"), dtype=float) / 255.0


@pytest.mark.parametrize("overlay", [True, False])
def test_snapshot_dark_fraction_is_the_packing_fraction(uniform_file, tmp_path, overlay):
    """A lattice packing at phi = 0.4 (exact) rendered at 9 px per disk: the fraction of
    dark pixels (grey below half) in a window inside the packing is phi."""
    path, phi = uniform_file
    out = tmp_path / "snap.png"
    args = ["render", path, "--frame", "0", "-o", out]
    r = run(*args, *([] if overlay else ["--no-overlay"]))
    assert r.exit_code == 0, r.output
    im = Image.open(out)
    assert im.size == (1080, 1080) and im.mode == ("RGB" if overlay else "L")
    g = grey(out)
    # The view is -60..60 d: the window |x|, |y| < 40 d avoids the rim and the caption.
    c = slice(540 - 360, 540 + 360)
    dark = (g[c, c] < 0.5).mean()
    assert dark == pytest.approx(phi, abs=0.02)


def test_snapshot_resolution_view_and_camera_levels(uniform_file, tmp_path):
    path, phi = uniform_file
    out = tmp_path / "cam.png"
    r = run("render", path, "--frame", "-1", "-o", out, "--view", -20, -20, 20, 20,
            "--pixel-size", 0.1, "--no-overlay", "--contrast", 0.5, "--background", 0.8)
    assert r.exit_code == 0, r.output
    g = grey(out)
    assert g.shape == (400, 400)
    # Transmitted light: mean grey = background (1 - contrast phi).
    assert g.mean() == pytest.approx(0.8 * (1 - 0.5 * phi), abs=0.01)


@pytest.mark.skipif(not HAVE_FFMPEG, reason="ffmpeg not installed (Debian package ffmpeg)")
def test_mp4_movie(crack_run, tmp_path):
    out = tmp_path / "movie.mp4"
    r = run("render", crack_run.path, "-o", out, "--size", 301)
    assert r.exit_code == 0, r.output
    data = out.read_bytes()
    assert data[4:8] == b"ftyp"
    probe = shutil.which("ffprobe")
    if probe:
        import subprocess
        res = subprocess.run([probe, "-v", "error", "-count_frames", "-select_streams", "v:0",
                              "-show_entries", "stream=nb_read_frames,width,height",
                              "-of", "json", str(out)], capture_output=True, text=True)
        s = json.loads(res.stdout)["streams"][0]
        assert (int(s["nb_read_frames"]), s["width"], s["height"]) == (3, 302, 302)


def test_mp4_without_ffmpeg_is_a_one_line_error(crack_run, tmp_path, monkeypatch):
    monkeypatch.setattr(R.shutil, "which", lambda name: None)
    out = tmp_path / "movie.mp4"
    r = run("render", crack_run.path, "-o", out)
    one_line_error(r, "ffmpeg", "apt-get install ffmpeg")
    assert not out.exists() and list(tmp_path.iterdir()) == []


def test_gif_movie(ramp_run, tmp_path):
    out = tmp_path / "movie.gif"
    r = run("render", ramp_run.path, "-o", out, "--stride", 7, "--fps", 10)
    assert r.exit_code == 0, r.output
    im = Image.open(out)
    assert im.size == (640, 640)
    assert im.n_frames == 4                      # frames 0, 7, 14 and the last (19)
    assert im.info["duration"] == 100


def test_tiff_stack_and_sidecar(crack_run, tmp_path):
    out = tmp_path / "frames.tif"
    r = run("render", crack_run.path, "-o", out, "--pixel-size", 1.0, "--bits", 16,
            "--noise", 0.02, "--background", 0.8, "--blur", 1.0, "--seed", 5)
    assert r.exit_code == 0, r.output
    stack = tifffile.imread(out)
    assert stack.dtype == np.uint16 and stack.shape == (3, 250, 250)
    meta = json.loads((tmp_path / "frames.tif.json").read_text())
    assert meta["view"]["pixel_d"] == 1.0 and meta["view"]["x0_d"] == -125.0
    assert [f["index"] for f in meta["frames"]] == [0, 1, 2]
    assert meta["camera"]["noise"] == 0.02 and meta["bits"] == 16
    assert meta["frames"][2]["time_tau"] == pytest.approx(121.0)
    # The same seed gives the same frames.
    out2 = tmp_path / "again.tif"
    run("render", crack_run.path, "-o", out2, "--pixel-size", 1.0, "--bits", 16,
        "--noise", 0.02, "--background", 0.8, "--blur", 1.0, "--seed", 5)
    np.testing.assert_array_equal(stack, tifffile.imread(out2))


def test_folder_of_frames(crack_run, tmp_path):
    out = tmp_path / "frames"
    r = run("render", crack_run.path, "-o", out, "--size", 200, "--stride", 2)
    assert r.exit_code == 0, r.output
    names = sorted(p.name for p in out.iterdir())
    assert names == ["frame_00000.png", "frame_00002.png", "frames.json"]
    im = Image.open(out / "frame_00002.png")
    assert im.mode == "L" and im.size == (200, 200)     # no overlay: a camera image
    meta = json.loads((out / "frames.json").read_text())
    assert [f["file"] for f in meta["frames"]] == ["frame_00000.png", "frame_00002.png"]
    # A second render into the same folder: its frames exist (refused without --force);
    # one of other frames would mix two renders (refused even with --force).
    one_line_error(run("render", crack_run.path, "-o", out, "--stride", 2),
                   "frame_00000.png: file exists")
    one_line_error(run("render", crack_run.path, "-o", out, "--frame", 1, "--force"),
                   "earlier render")
    assert run("render", crack_run.path, "-o", out, "--stride", 2, "--force").exit_code == 0


def test_bad_input(crack_run, tmp_path):
    one_line_error(run("render", tmp_path / "missing.h5", "-o", tmp_path / "a.gif"),
                   "no such file")
    snap = tmp_path / "snap.png"
    snap.write_bytes(b"keep me")
    one_line_error(run("render", crack_run.path, "--frame", 3, "-o", snap), "out of range")
    one_line_error(run("render", crack_run.path, "--frame", -4, "-o", snap), "out of range")
    assert snap.read_bytes() == b"keep me"              # untouched
    blocker = tmp_path / "file"
    blocker.write_text("x")
    one_line_error(run("render", crack_run.path, "--frame", 0, "-o", blocker / "s.png"),
                   "cannot write")
    one_line_error(run("render", crack_run.path, "-o", tmp_path / "no" / "dir" / "m.gif"),
                   "does not exist")
    one_line_error(run("render", crack_run.path, "-o", snap), "--frame")
    one_line_error(run("render", crack_run.path, "-o", tmp_path / "m.avi"), "unknown output")
    one_line_error(run("render", crack_run.path, "-o", tmp_path / "m.gif", "--bits", 16),
                   "16-bit")
    one_line_error(run("render", crack_run.path, "--frame", 0, "-o", snap,
                       "--view", 0, 0, 0, 10), "bad view")
    assert list(p.name for p in tmp_path.iterdir() if p.name.startswith(".")) == []


def test_help_explains_every_option():
    r = run("render", "--help")
    assert r.exit_code == 0
    for opt in ("--output", "--frame", "--stride", "--size", "--pixel-size", "--view",
                "--fps", "--overlay", "--contrast", "--background", "--blur", "--noise",
                "--gradient", "--gradient-angle", "--seed", "--bits", "--quiet"):
        assert opt in r.output, opt
    assert r.output.count("[default:") >= 16


def test_rendered_frame_has_a_scale_bar(crack_run, tmp_path):
    """A rendered frame with overlay carries a scale bar in its bottom-left corner: a
    black bar whose length is the 1-2-5 length nearest below a fifth of the view (the
    crack run's view is its domain, 250 d wide over 1080 pixels: a 50 d bar of
    50 * 1080 / 250 = 216 pixels); without overlay there is none."""
    out = tmp_path / "bar.png"
    r = run("render", crack_run.path, "--frame", "-1", "-o", out)
    assert r.exit_code == 0, r.output
    rgb = np.asarray(Image.open(out).convert("RGB")).astype(int)
    h, w, _ = rgb.shape
    corner = rgb[int(0.8 * h):, : int(0.4 * w)]
    black = (corner.max(axis=2) < 10)

    def longest_run(row):
        best = n = 0
        for b in row:
            n = n + 1 if b else 0
            best = max(best, n)
        return best

    assert max(longest_run(row) for row in black) == pytest.approx(50 * 1080 / 250, abs=2)
    plain = tmp_path / "plain.png"
    assert run("render", crack_run.path, "--frame", "-1", "-o", plain, "--no-overlay").exit_code == 0
    g = np.asarray(Image.open(plain).convert("L")).astype(int)[int(0.8 * h):, : int(0.4 * w)]
    assert max(longest_run(row) for row in (g < 10)) < 100
