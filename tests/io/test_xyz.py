"""Extended XYZ files (taichigran.io.xyz): an exact round trip."""

import numpy as np

from taichigran.io.xyz import read_xyz, write_xyz

from support.text_frames import random_frames


def test_xyz_round_trip_is_exact(tmp_path):
    frames = random_frames(count=2)
    path = tmp_path / "t.xyz"
    write_xyz(path, frames)
    lines = path.read_text().splitlines()
    assert lines[0] == "25"
    assert lines[1].startswith('Lattice="0.001 0 0 0 ') and 'Origin="0.0 -2e-05 ' in lines[1]
    assert "Properties=id:I:1:species:S:1:pos:R:3:radius:R:1:velo:R:3:omega:R:3" in lines[1]
    assert lines[2].split()[:2] == ["1", "X"]
    back = read_xyz(path)
    assert len(back) == 2
    for f, b in zip(frames, back):
        assert b["step"] == f["step"] and b["time"] == f["time"]
        np.testing.assert_allclose(b["box"], f["box"], rtol=1e-15, atol=0)  # origin + edge length
        np.testing.assert_array_equal(b["id"], np.arange(1, 26))
        for key in ("position", "radius", "velocity", "angular_velocity"):
            np.testing.assert_array_equal(b[key], f[key])
