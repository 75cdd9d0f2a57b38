"""``rotsins render``: a playable MP4 and GIF of a 10 s window, read back with the right frame
count, and its bad input, through the installed command in a subprocess (MuJoCo's offscreen renderer
on EGL, imageio's ffmpeg and GIF writers)."""


import imageio.v3 as iio
import imageio_ffmpeg
import numpy as np
import pytest
from conftest import cli, rotsins
from rotsins_mj.viewer.video import SIZE, Caption, caption_height

#: The least mean brightness (0-255) of the picture below the caption: the render before it was
#: lit measured 22, the lit one 147 on a recorded window at the default size (a light background,
#: the model at its colours).
SCENE_MEAN = 90



def _check_video(path, n, width, height):
    """The frames: n of width x height; the model drawn and moving; the timeline strip filling;
    the caption band (scenario and simulated time) along the top, its text changing with the time;
    the picture light (mean above SCENE_MEAN)."""
    frames = iio.imread(path, index=None)
    assert frames.shape == (n, height, width, 3)
    top = caption_height(height)
    scene = frames[:, top + 2:-8].astype(int)
    # the model is drawn (not a blank frame) and it moves over the window
    assert scene[0].std() > 10
    assert np.abs(scene[-1] - scene[0]).max() > 50
    assert scene.mean() > SCENE_MEAN, scene.mean()
    # the caption: a dark band with white text in it, which changes as the time does
    band = frames[:, 1:top - 1].mean(-1)
    assert np.median(band) < 40 and (band[0] > 200).sum() > 20
    assert np.abs(band[-1] - band[0]).max() > 100
    # the timeline strip fills: frame k has (k + 1) / n of the bottom rows bright
    bright = (frames[:, -2, :, :].mean(-1) > 128).mean(1)
    np.testing.assert_allclose(bright, (np.arange(n) + 1) / n, atol=2.0 / width)
    return frames


def test_mp4_of_a_recorded_window(short_dataset, tmp_path):
    """At the default size, 1280 x 720."""
    out = tmp_path / "window.mp4"
    r = rotsins("render", short_dataset, "--out", out, "--start", 0.5, "--seconds", 3, "--fps", 10)
    assert r.returncode == 0, r.stderr
    assert "30/30" in r.stderr                       # the tqdm progress bar ran to the end
    _check_video(out, 30, *SIZE)
    frames, secs = imageio_ffmpeg.count_frames_and_secs(str(out))   # ffmpeg itself plays it through
    assert frames == 30 and secs == pytest.approx(3.0, abs=0.15)
    assert not list(tmp_path.glob("*.part*"))


def test_caption_names_the_scenario_and_time():
    """The caption band is the text it says: drawn again for the same name and time it is the
    same pixels, for another time other pixels."""
    frame = np.zeros((720, 1280, 3), np.uint8)
    c = Caption("swing-four-position", 720)
    a = c.draw(frame.copy(), 451.8)[:c.rows]
    np.testing.assert_array_equal(a, c.draw(frame.copy(), 451.8)[:c.rows])
    assert np.abs(a.astype(int) - c.draw(frame.copy(), 451.9)[:c.rows]).max() > 100
    assert np.abs(a.astype(int) - Caption("static-reversal", 720).draw(frame.copy(), 451.8)[:c.rows]).max() > 100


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
