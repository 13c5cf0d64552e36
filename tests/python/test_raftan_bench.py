"""The benchmark script runs end to end on a small synthetic trajectory."""

from raftan import bench


def test_bench_small(tmp_path, capsys):
    path = tmp_path / "small.h5"
    rc = bench.main(["--frames", "8", "--radius", "60", "--repeat", "1", "--keep", str(path),
                     "--movie-frames", "4", "--image-frames", "12", "--image-size", "256"])
    out = capsys.readouterr().out
    assert path.exists()
    assert "wall time: median" in out and "peak memory (maxrss)" in out
    assert "raftan image (12 frames of 256 x 256 px)" in out
    assert "raftan render --frame -1" in out and "raftan plot -o DIR" in out
    assert "5 of 8 frames" in out and "extrapolated" in out   # stride 2 and the last frame
    # Timing targets belong to `make bench`, not to a test on a shared machine: only the verdict
    # and the exit status must agree.
    assert ("within targets" in out) == (rc == 0) and ("OUTSIDE TARGETS" in out) == (rc == 1)
