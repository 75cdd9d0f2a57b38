"""``rotsins render``: the model posed by a run's truth, drawn by MuJoCo's offscreen renderer, to
MP4 (imageio's ffmpeg plugin, H.264) or GIF.

The source is a run directory or dataset file (its recorded truth), or a scenario, which is then
simulated for the window first (physics only, no sensor errors: the truth needs none). Frame k
shows the epoch nearest to start + k / fps; the camera looks at the vehicle case and the IMU on
its turntable from the south-east, lit by a brighter headlight than the model's own, over a light
background (where the depth buffer holds the far plane, nothing was drawn). A caption
band along the top edge names the scenario and the simulated time (drawn into the RGB frame with
PIL, which matplotlib brings, in matplotlib's DejaVu Sans: MuJoCo's text overlay needs a window
context). A timeline strip along the bottom edge fills as the window plays (it also keeps
consecutive frames distinct, which GIF writers would otherwise merge, changing the frame count).
MUJOCO_GL defaults to egl (headless); it must be set before mujoco is first imported.
"""

import io
import os

os.environ.setdefault("MUJOCO_GL", "egl")

from pathlib import Path  # noqa: E402

import imageio.v2 as imageio  # noqa: E402
import imageio_ffmpeg  # noqa: E402
import mujoco  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib import font_manager  # noqa: E402
from PIL import Image, ImageDraw, ImageFont  # noqa: E402
from tqdm import tqdm  # noqa: E402

from ..io.atomic import refused  # noqa: E402
from ..io.dataset_writer import check_writable  # noqa: E402
from ..refusal import UserError  # noqa: E402
from .panels import clock  # noqa: E402
from .pose import Poser, rig_of  # noqa: E402
from .recording import Epoch, open_recording  # noqa: E402

FORMATS = (".mp4", ".gif")
SIZE = (1280, 720)                      # px, the default frame
HEADLIGHT = dict(ambient=0.45, diffuse=0.65, specular=0.15)    # the model's own (0.1, 0.4) leaves it dim
CAMERA = dict(distance=1.8, azimuth=125.0, elevation=-24.0)    # about the vehicle case's centre
SKY = (205, 214, 226)                   # the background where nothing is drawn (MuJoCo's is black)
CAPTION_ROWS = 1 / 18                   # the caption band's height, of the frame's
CAPTION_BAND, CAPTION_TEXT = (20, 20, 20), (255, 255, 255)


def frame_times(start, seconds, fps):
    """The simulated times of the frames, s: start + k / fps, at least one frame."""
    return start + np.arange(max(1, round(seconds * fps))) / fps


def _recorded(source, start, seconds, fps):
    """(rig, epochs, scenario name) of a run directory or dataset file over the window."""
    rec = open_recording(source)
    if start + seconds > rec.duration + 1e-9:
        raise UserError(f"{source}: the window {start:g} s + {seconds:g} s is past the run's end "
                        f"({rec.duration:g} s); allowed --start + --seconds <= {rec.duration:g}")
    times = frame_times(start, seconds, fps)
    return rig_of(rec.info, source), [rec.epoch(t) for t in times], rec.info.name


def _simulated(name, start, seconds, fps):
    """(rig, epochs, scenario name) of a scenario simulated from 0 to the window's end."""
    from .. import scenario
    from ..sim.model import open_rig
    from ..sim.sequential import ideal_stream

    sc = scenario.load(name, hours=(start + seconds) / 3600.0, alignment_hours=0)   # the motion from 0 alone
    rig = open_rig(sc)
    want = np.round(frame_times(start, seconds, fps) * sc.imu_rate).astype(int)
    epochs = []
    for chunk in ideal_stream(sc, rig):
        tr = chunk.truth
        for i in want[(want >= tr.i0) & (want < tr.i0 + len(tr))]:
            j = i - tr.i0
            epochs.append(Epoch(i / sc.imu_rate, tr.q_nb[j], tr.turntable_angle[j], tr.mount[j], {}))
    return rig, epochs, sc.name


def epochs_of(source, start, seconds, fps):
    """A run directory or dataset file if ``source`` is a path to one, else a scenario."""
    p = Path(source)
    if p.is_dir() or p.suffix.lower() in (".h5", ".hdf5"):
        return _recorded(source, start, seconds, fps)
    return _simulated(source, start, seconds, fps)


def _encode(tmp, out, fps, frames, n):
    """Write the ``n`` frames to the video file ``tmp`` (to be renamed ``out``): an MP4 by ffmpeg, then read back (imageio
    does not check ffmpeg's exit: a file it could not finish, at a full disk or a file size limit,
    would pass); a GIF encoded in memory and written whole (the GIF writer's failing close is
    retried at its deallocation)."""
    if tmp.suffix.lower() == ".mp4":
        with imageio.get_writer(tmp, format="FFMPEG", fps=fps, codec="libx264", quality=7, macro_block_size=8,
                                ffmpeg_log_level="error") as writer:
            for f in frames:
                writer.append_data(f)
        try:
            got = imageio_ffmpeg.count_frames_and_secs(str(tmp))[0]
        except RuntimeError:
            got = 0
        if got != n:
            raise UserError(f"{out}: cannot write (ffmpeg could finish {got} of {n} frames: a full disk or a file "
                            "size limit?); nothing is left under that name")
        return
    buf = io.BytesIO()
    with imageio.get_writer(buf, format="GIF", mode="I", duration=1000.0 / fps, loop=0) as writer:
        for f in frames:
            writer.append_data(f)
    tmp.write_bytes(buf.getvalue())


def timeline(frame, k, n, rows=4):
    """Draw frame k of n's timeline strip (the bottom ``rows`` pixel rows) in place."""
    width = frame.shape[1]
    filled = int(round(width * (k + 1) / n))
    frame[-rows:, :filled] = (235, 235, 235)
    frame[-rows:, filled:] = (40, 40, 40)
    return frame


def caption_height(height):
    """The caption band's height in pixel rows for a frame ``height`` rows high."""
    return max(12, int(round(height * CAPTION_ROWS)))


class Caption:
    """Draws the caption band, the scenario's name and the simulated time, along the top edge of
    frames ``height`` rows high."""

    def __init__(self, name, height):
        self.name, self.rows = name, caption_height(height)
        self.font = ImageFont.truetype(font_manager.findfont("DejaVu Sans"), int(self.rows * 0.72))

    def draw(self, frame, t):
        """Draw the caption for simulated time t (s) into the (H, W, 3) uint8 frame, in place."""
        band = Image.new("RGB", (frame.shape[1], self.rows), CAPTION_BAND)
        ImageDraw.Draw(band).text((self.rows // 3, self.rows // 2), f"{self.name}    t = {clock(t)}  ({t:.2f} s)",
                                  fill=CAPTION_TEXT, font=self.font, anchor="lm")
        frame[:self.rows] = np.asarray(band)
        return frame


def _with_sky(renderer, data, camera, far):
    """The frame of ``data`` seen by ``camera`` (H, W, 3) uint8, SKY where the depth is ``far``
    (m: nothing drawn there)."""
    renderer.update_scene(data, camera)
    frame = renderer.render()
    renderer.enable_depth_rendering()
    depth = renderer.render()
    renderer.disable_depth_rendering()
    frame[depth >= 0.999 * far] = SKY
    return frame


def render(source, out, seconds=10.0, fps=25, start=0.0, size=SIZE, progress=True):
    """Render ``seconds`` of ``source`` from ``start`` (s) at ``fps`` to ``out`` (.mp4 or .gif);
    ``size`` is (width, height) in pixels. Returns the number of frames written."""
    out = Path(out)
    if out.suffix.lower() not in FORMATS:
        raise UserError(f"--out {out}: the video format is chosen by the suffix; allowed {', '.join(FORMATS)}")
    check_writable(out)
    rig, epochs, name = epochs_of(source, start, seconds, fps)
    model = rig.model
    width, height = size
    model.vis.global_.offwidth = max(model.vis.global_.offwidth, width)
    model.vis.global_.offheight = max(model.vis.global_.offheight, height)
    for key, value in HEADLIGHT.items():
        getattr(model.vis.headlight, key)[:] = value
    poser = Poser(rig)
    camera = mujoco.MjvCamera()
    camera.lookat[:] = poser.pose(epochs[0]).xpos[rig.body_vehicle]     # the gimbals' centre: it stays
    camera.distance, camera.azimuth, camera.elevation = CAMERA["distance"], CAMERA["azimuth"], CAMERA["elevation"]
    caption = Caption(name, height)
    far = model.vis.map.zfar * model.stat.extent
    tmp = out.with_name(out.name + ".part" + out.suffix)
    def frames(renderer):
        for k, e in enumerate(tqdm(epochs, unit="frame", disable=not progress)):
            yield timeline(caption.draw(_with_sky(renderer, poser.pose(e), camera, far), e.t), k, len(epochs))
    try:
        with mujoco.Renderer(model, height, width) as renderer:
            _encode(tmp, out, fps, frames(renderer), len(epochs))
        os.replace(tmp, out)
    except OSError as exc:
        raise refused(out, exc) from None
    finally:
        tmp.unlink(missing_ok=True)
    return len(epochs)
