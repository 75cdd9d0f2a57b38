"""``rotsins render``: a playable MP4 and GIF of a 10 s window, read back with the right frame
count, and its bad input, through the installed command in a subprocess (MuJoCo's offscreen renderer
on EGL, imageio's ffmpeg and GIF writers)."""


import imageio.v3 as iio
import imageio_ffmpeg
import numpy as np
import pytest
from conftest import cli, rotsins




def _check_video(path, n, width, height):
    frames = iio.imread(path, index=None)
    assert frames.shape == (n, height, width, 3)
    # the model is drawn (not a blank frame) and it moves over the window
    assert frames[0].std() > 10
    assert np.abs(frames[-1, :-8].astype(int) - frames[0, :-8]).max() > 50
    # the timeline strip fills: frame k has (k + 1) / n of the bottom rows bright
    bright = (frames[:, -2, :, :].mean(-1) > 128).mean(1)
    np.testing.assert_allclose(bright, (np.arange(n) + 1) / n, atol=2.0 / width)
    return frames


def test_mp4_of_a_recorded_window(short_dataset, tmp_path):
    out = tmp_path / "window.mp4"
    r = rotsins("render", short_dataset, "--out", out, "--start", 0.5, "--seconds", 10, "--fps", 10,
                "--width", 320, "--height", 240)
    assert r.returncode == 0, r.stderr
    assert "100/100" in r.stderr                     # the tqdm progress bar ran to the end
    _check_video(out, 100, 320, 240)
    frames, secs = imageio_ffmpeg.count_frames_and_secs(str(out))   # ffmpeg itself plays it through
    assert frames == 100 and secs == pytest.approx(10.0, abs=0.15)
    assert not list(tmp_path.glob("*.part*"))


def test_gif_of_a_simulated_scenario(tmp_path):
    out = tmp_path / "window.gif"
    r = rotsins("render", "swing-four-position", "--out", out, "--seconds", 10, "--fps", 5,
                "--width", 160, "--height", 120, "--quiet")
    assert r.returncode == 0, r.stderr
    _check_video(out, 50, 160, 120)
    assert iio.immeta(out, index=0)["duration"] == pytest.approx(200, abs=10)    # ms per frame


def test_bad_render_input(short_dataset, tmp_path):
    for args, says in (
        (("--out", tmp_path / "x.avi"), "allowed .mp4, .gif"),
        (("--out", tmp_path / "x.mp4", "--start", 5, "--seconds", 10), "past the run's end"),
        (("--out", tmp_path / "x.mp4", "--fps", 0), "--fps = 0: allowed 1 to 120"),
    ):
        r = cli("render", short_dataset, *args)
        assert r.returncode == 2, r.stderr
        lines = r.stderr.strip().splitlines()
        assert says in lines[-1] and "Traceback" not in r.stderr, r.stderr
        assert len(lines) == 1 or lines[0].startswith("usage:"), r.stderr     # or argparse's usage
    assert not list(tmp_path.iterdir())
