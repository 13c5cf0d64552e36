"""The benchmark script runs end to end on a small synthetic trajectory."""

from raftan import bench


def test_bench_small(tmp_path, capsys):
    path = tmp_path / "small.h5"
    rc = bench.main(["--frames", "8", "--radius", "60", "--repeat", "1", "--keep", str(path)])
    out = capsys.readouterr().out
    assert path.exists()
    assert "wall time: median" in out and "peak memory (maxrss)" in out
    assert rc == 0                                   # a small file is well within targets
