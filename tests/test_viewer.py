"""``rotsins view``: the page in a real browser (nothing reached but the local server), bad
input, and the pieces under them.

Everything is real: a run directory written by ``rotsins run`` (36 s of physics), the installed
command in a subprocess, a viser server, Debian's headless Chromium driven by Playwright.
"""

import re
import shutil
import socket
import subprocess
import time

import h5py
import imageio.v3 as iio
import mujoco
import numpy as np
import pytest
import viser

from rotsins_mj.rotations import attitude_error, rotvec_to_quat, quat_mul
from rotsins_mj.viewer.panels import NAV_STARTS, with_lines, y_range
from rotsins_mj.viewer.pose import Poser, magnified, rig_of
from rotsins_mj.viewer.scene import ModelScene
from rotsins_mj import cli, scenario
from rotsins_mj.viewer.app import Viewer, live_recording
from rotsins_mj.viewer.recording import open_recording
from rotsins_mj.nav.schemes import SCHEMES
from conftest import ROTSINS, RUN_HOURS, rotsins

TURNTABLE_RGB = (242, 140, 26)                # rotor_disc rgba 0.95 0.55 0.10 in the MJCF
SCENE_W = 660                                 # px of the 1000 px page left of the GUI panel
BROWSER_ARGS = ["--no-sandbox", "--enable-unsafe-swiftshader", "--use-angle=swiftshader"]



def browser_path():
    for name in ("chromium-headless-shell", "chromium"):
        if shutil.which(name):
            return shutil.which(name)
    pytest.fail("no headless Chromium: .ci/run installs Debian's chromium-headless-shell with apt-get")


def one_error_line(r):
    assert r.returncode == 2, (r.returncode, r.stdout, r.stderr)
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("rotsins: error: "), r.stderr
    assert "Traceback" not in r.stderr
    return lines[0]


def view_error(capsys, *args):
    """``rotsins view ARGS`` through cli.main in this process (the subprocess path is tested by
    test_port_in_use): the one error line it printed, after checking the exit status 2."""
    code = cli.main(["view", *map(str, args)])
    err = capsys.readouterr().err
    return one_error_line(subprocess.CompletedProcess(args, code, "", err))


# ---- the pieces -----------------------------------------------------------------------------

def test_recording_reads_lazily_and_poses_the_model(run_dir, dataset_run_dir):
    """A run directory shows its playback file (every tenth epoch), a dataset file every epoch;
    both the recorded rows to the bit."""
    rec = open_recording(run_dir)
    assert rec.schemes == tuple(SCHEMES)
    assert rec.duration == pytest.approx(36.0)
    assert set(rec.info.evaluation) == set(SCHEMES)
    assert rec.info.summary["scenario"] == "swing-four-position"
    rig = rig_of(rec.info, run_dir)
    poser = Poser(rig)
    with h5py.File(dataset_run_dir / "run.h5") as f:
        q_nb, mount = f["truth/q_nb"][4000], f["truth/mount"][4000]
        q_est = f["nav/conventional/q_nb"][4000]
    e = rec.epoch(20.0)
    np.testing.assert_array_equal(e.q_nb, q_nb)
    np.testing.assert_array_equal(e.nav["conventional"], q_est)
    d = poser.pose(e)
    # the case body of the posed model is the recorded vehicle attitude (n at the IMU vs world: 1e-6)
    assert np.abs(attitude_error(d.xquat[rig.body_vehicle], q_nb)).max() < 1e-6
    np.testing.assert_allclose(d.qpos[rig.qadr_mount], mount, rtol=0, atol=1e-15)
    # mount exaggeration about the first epoch: the drawn deflection is ref + k (m - ref)
    ref = rec.epoch(0.0).mount
    d = poser.pose(e, 1000.0, ref)
    np.testing.assert_allclose(d.qpos[rig.qadr_mount], ref + 1000.0 * (mount - ref), rtol=1e-12)
    # a window of the truth motion is a thinned slice, with the turntable rate
    w = open_recording(dataset_run_dir / "run.h5").window(0.0, 36.0, 300)
    assert 300 <= len(w["t"]) <= 320 and w["t"][0] == 0.0 and w["t"][-1] <= 36.0
    assert np.ptp(np.rad2deg(w["roll"])) > 2.0         # the table swings
    with h5py.File(dataset_run_dir / "run.h5") as f:   # strided rows of the file, rate by forward difference
        k = np.arange(0, 7201, 24)
        a = f["truth/turntable_angle"][:]
        np.testing.assert_array_equal(w["turntable"], a[k])
        np.testing.assert_allclose(w["rate"][:-1], (a[k[:-1] + 1] - a[k[:-1]]) * 200, rtol=0, atol=1e-18)


def test_playback_is_every_tenth_epoch_of_the_dataset(run_dir, dataset_run_dir):
    """The default run directory's playback file holds the dataset's truth and vehicle attitudes
    at every tenth epoch (20 Hz), to the bit, and the directory is small: at most 45 MB per
    simulated hour (1 GB a day) beyond the report and figures."""
    with h5py.File(run_dir / "playback.h5") as p, h5py.File(dataset_run_dir / "run.h5") as f:
        assert p.attrs["playback_rate_hz"] == 20.0 and p.attrs["complete"]
        for key in ("truth/q_nb", "truth/turntable_angle", "truth/mount", "nav/improved/q_nb", "nav/conventional/q_nb"):
            np.testing.assert_array_equal(p[key][()], f[key][::10])
        np.testing.assert_array_equal(p["time"][()], f["time"][::10])
    assert not (run_dir / "run.h5").exists()
    data = sum(f.stat().st_size for f in run_dir.iterdir() if f.suffix == ".h5")
    assert data <= 45e6 * RUN_HOURS, data
    w = open_recording(run_dir).window(0.0, 36.0, 300)
    assert 300 <= len(w["t"]) <= 361 and w["t"][-1] <= 36.0


def test_a_run_directory_with_only_its_full_rate_dataset_shows_it(dataset_run_dir, tmp_path):
    """A run directory written before runs had a playback file (run.h5, no playback.h5) shows
    its dataset at the full rate."""
    old = tmp_path / "old"
    old.mkdir()
    for f in dataset_run_dir.iterdir():
        if f.name != "playback.h5":
            shutil.copy(f, old / f.name)
    rec = open_recording(old)
    assert rec.store.rate == 200.0 and rec.schemes == tuple(SCHEMES) and rec.info.summary is not None


def test_ghost_magnifies_the_attitude_error():
    q_true = rotvec_to_quat(np.array([0.1, -0.2, 0.3]))
    phi = np.array([2e-5, -1e-5, 3e-5])                 # rad, n-frame
    q_est = quat_mul(rotvec_to_quat(-phi), q_true)       # C_est = (I - [phi x]) C_true
    np.testing.assert_allclose(magnified(q_est, q_true, 1.0), q_est, atol=1e-15)
    np.testing.assert_allclose(attitude_error(magnified(q_est, q_true, 1000.0), q_true), 1000 * phi, rtol=1e-6)


def test_lines_are_inserted_at_their_times():
    """The navigation's start (6.5 s) and the playback time (3.5 s, before it): each line rises to
    the data's top at its own time only, the series interpolated there."""
    x = np.linspace(0.0, 10.0, 11)
    y = x ** 2
    x2, y2, start, now = with_lines(x, [y], [6.5, 3.5])
    assert np.all(np.diff(x2) >= 0) and len(x2) == 17
    for t, line in ((3.5, now), (6.5, start)):
        k = int(np.searchsorted(x2, t))
        np.testing.assert_array_equal(x2[k:k + 3], t)
        np.testing.assert_allclose(y2[k:k + 3], np.interp(t, x, y))
        assert line[k + 1] == y.max() and np.all(np.delete(line, k + 1) == y.min())


def test_y_range_is_that_of_the_finite_values():
    """The fixed y range of a chart whose series hold NaN (an alignment's span): the finite
    values' span widened 5 % each side; a constant or an all-NaN chart still gets an axis."""
    nan = np.nan
    assert y_range([np.array([nan, 1.0, 3.0]), np.array([nan, -1.0])]) == pytest.approx((-1.2, 3.2))
    assert y_range([np.array([nan, 2.0, 2.0])]) == (0.0, 4.0)
    assert y_range([np.array([nan, nan])]) == (-1.0, 1.0)


MJCF_ALL_GEOMS = """<mujoco><asset><mesh name="tet" vertex="0 0 0 1 0 0 0 1 0 0 0 1"/></asset>
<worldbody><geom type="plane" size="1 1 0.1"/><body name="b" pos="0 0 1"><joint type="hinge"/>
<geom name="box" type="box" size=".1 .2 .3" rgba="1 0 0 1"/><geom name="cyl" type="cylinder" size=".1 .2"/>
<geom name="sph" type="sphere" size=".1"/><geom name="cap" type="capsule" size=".05 .2"/>
<geom name="ell" type="ellipsoid" size=".1 .2 .3"/><geom name="msh" type="mesh" mesh="tet" rgba="0 1 0 .5"/>
</body></worldbody></mujoco>"""


def test_scene_has_every_geom_of_the_model():
    model = mujoco.MjModel.from_xml_string(MJCF_ALL_GEOMS)
    server = viser.ViserServer(host="127.0.0.1", port=_free_port(), verbose=False)
    try:
        ms = ModelScene(server.scene, model)
        nodes = server.scene._handle_from_node_name           # viser's own record of the scene tree
        kinds = {name: type(h).__name__ for name, h in nodes.items()}
        assert kinds["/model/b/box"] == "BoxHandle" and kinds["/model/b/cyl"] == "CylinderHandle"
        assert kinds["/model/b/sph"] == kinds["/model/b/ell"] == "IcosphereHandle"
        assert kinds["/model/b/cap"] == kinds["/model/b/msh"] == "MeshHandle"
        assert kinds["/ground"] == "GridHandle" and set(ms.bodies) == {1}
        np.testing.assert_allclose(nodes["/model/b/box"].dimensions, [0.2, 0.4, 0.6])
        assert tuple(nodes["/model/b/box"].color) == (255, 0, 0)
        assert nodes["/model/b/msh"].opacity == pytest.approx(0.5)
        assert len(nodes["/model/b/msh"].vertices) == 4
    finally:
        server.stop()


def test_viewer_poses_triads_and_ghosts(run_dir):
    rec = open_recording(run_dir)
    server = viser.ViserServer(host="127.0.0.1", port=_free_port(), verbose=False)
    try:
        v = Viewer(server, rec, rig_of(rec.info, run_dir))
        v.t = 30.0
        v.show()
        e, rig = rec.epoch(30.0), v.rig
        nodes = server.scene._handle_from_node_name
        np.testing.assert_allclose(nodes["/model/case"].wxyz, v.poser.data.xquat[rig.body_vehicle])
        np.testing.assert_allclose(v.b.frame.wxyz, nodes["/model/case"].wxyz)
        for name, g in v.ghosts.items():
            np.testing.assert_allclose(g.frame.wxyz, magnified(e.nav[name], e.q_nb, 1000.0), atol=1e-12)
            err = np.abs(attitude_error(g.frame.wxyz, e.q_nb)).max()
            assert 1000 * 0.9 * np.abs(attitude_error(e.nav[name], e.q_nb)).max() < err
        # in a row west of the vehicle (away from the GUI panel, which covers the page's east side)
        xs = sorted(g.frame.position[0] for g in v.ghosts.values())
        assert xs[-1] < nodes["/model/case"].position[0] - 0.5 and min(np.diff(xs)) > 0.5
        assert all(g.frame.visible and g.label.visible for g in v.ghosts.values())
        assert "ghosts west of the vehicle, error x1000: conventional" in v.p.readout.content
        assert v.p.time.value == pytest.approx(30.0)
        assert "t = 0:00:30.00" in v.p.readout.content
        assert set(v.p.errors[0].ys[0].shape) == {len(rec.info.evaluation["conventional"])}
    finally:
        server.stop()


@pytest.fixture(scope="module")
def dual_run(tmp_path_factory):
    """A run directory of the dual-axis model under the swing, 18 s, its axes indexing fast
    (90 deg/s, 1 s dwells) so that both turn through 180 deg and back."""
    from rotsins_mj.jobs.run import run
    from rotsins_mj.studies import DUAL_AXIS
    sc = scenario.load("swing-four-position", hours=0.005, alignment_hours=0, changes=[DUAL_AXIS]).with_steps(
        dwell_before_s=1.0, rate_dps=90.0, accel_dps2=360.0)
    out = tmp_path_factory.mktemp("dual") / "run"
    run(sc, out, progress=False)
    return out


def test_the_dual_axis_model_shows_both_rotors_turning(dual_run):
    """Posed from the recorded truth, each rotor of the dual-axis model turns against what carries
    it by its own axis's angle (the outer about the stator's z, the inner about the outer rotor's
    x: to rounding); the truth-motion window charts both axes (angle and rate each) through their
    turns; the readout names each axis."""
    from rotsins_mj.rotations import axis_rot
    rec = open_recording(dual_run)
    rig = rig_of(rec.info, dual_run)
    assert rec.axes == rig.turntable_axes == ("z", "x")
    poser = Poser(rig)
    outer, inner = (rig.model.jnt_bodyid[j] for j in rig.jnt_turntable)
    stator = rig.model.body_parentid[outer]
    for t in (3.0, 8.0, 16.0):
        e = rec.epoch(t)
        R = {b: poser.pose(e).xmat[b].reshape(3, 3) for b in (stator, outer, inner)}
        np.testing.assert_allclose(R[stator].T @ R[outer], axis_rot([0, 0, 1], e.turntable[0]), atol=1e-12)
        np.testing.assert_allclose(R[outer].T @ R[inner], axis_rot([1, 0, 0], e.turntable[1]), atol=1e-12)
    w = rec.window(0.0, 18.0, 300)
    assert w["turntable"].shape == w["rate"].shape == (len(w["t"]), 2)
    assert np.all(np.ptp(w["turntable"], 0) > 3.1) and np.all(np.abs(w["rate"]).max(0) > np.deg2rad(80.0))
    server = viser.ViserServer(host="127.0.0.1", port=_free_port(), verbose=False)
    try:
        v = Viewer(server, rec, rig)
        v.t = 8.0
        v.show()
        assert re.search(r"turntable z -?\d+\.\d{3}, x -?\d+\.\d{3} deg", v.p.readout.content)
    finally:
        server.stop()


def test_a_playback_file_of_before_several_axes_plays_as_one_axis(run_dir, tmp_path):
    """A playback file of version 1 (single-axis: truth/turntable_angle 1-D, no turntable_axes)
    plays as one of the axis z: its epochs and windows are today's file's, to the bit."""
    old = tmp_path / "playback.h5"
    shutil.copyfile(run_dir / "playback.h5", old)
    with h5py.File(old, "r+") as f:
        f.attrs["playback_version"] = 1
        del f.attrs["turntable_axes"]
        angle = f["truth/turntable_angle"][:, 0]
        del f["truth/turntable_angle"]
        f.create_dataset("truth/turntable_angle", data=angle)
    then, now = open_recording(old), open_recording(run_dir / "playback.h5")
    assert then.axes == now.axes == ("z",)
    np.testing.assert_array_equal(then.epoch(20.0).turntable, now.epoch(20.0).turntable)
    for key in ("turntable", "rate"):
        np.testing.assert_array_equal(then.window(0.0, 36.0, 100)[key], now.window(0.0, 36.0, 100)[key])


def test_charts_mark_where_the_navigation_starts_after_an_alignment(aligned_run):
    """After a self-alignment every chart gets a "navigation starts" line at its end (the
    alignment's phase left of it; the motion charts' window holds it at t = 0 too, at its edge)."""
    sc, out, _ = aligned_run
    rec = open_recording(out)
    assert rec.info.nav_start == pytest.approx(sc.nav_start)
    server = viser.ViserServer(host="127.0.0.1", port=_free_port(), verbose=False)
    try:
        v = Viewer(server, rec, rig_of(rec.info, out))
        v.show()
        # no ghost while the alignment runs (no estimate yet), said in the readout, not the scene
        assert not any(g.frame.visible or g.label.visible for g in v.ghosts.values())
        assert "ghosts: none while the self-alignment runs" in v.p.readout.content
        for chart in v.p.errors:
            x, line = chart.handle.data[0], chart.handle.data[-2]          # the last: the now line
            assert chart.handle.series[-2]["label"] == NAV_STARTS
            assert x[np.argmax(line)] == pytest.approx(sc.nav_start)
    finally:
        server.stop()


def test_plain_dataset_shows_the_truth_only(dataset_run_dir, tmp_path):
    plain = tmp_path / "plain.h5"
    shutil.copy(dataset_run_dir / "run.h5", plain)
    with h5py.File(plain, "a") as f:                               # a dataset as rotsins dataset writes it
        del f["nav"]
    rec = open_recording(plain)
    assert rec.schemes == () and rec.info.evaluation == {} and rec.info.summary is None
    server = viser.ViserServer(host="127.0.0.1", port=_free_port(), verbose=False)
    try:
        v = Viewer(server, rec, rig_of(rec.info, plain))
        v.show()
        assert v.ghosts == {} and v.p.errors == [] and not v.p.ghosts.value
        assert "/ghost/conventional" not in server.scene._handle_from_node_name
        assert len(v.p.swing.x) > 100                              # the truth charts are there
    finally:
        server.stop()


def test_live_recording_is_the_run_being_simulated(dataset_run_dir):
    rec, _ = live_recording(scenario.load("swing-four-position", hours=RUN_HOURS, alignment_hours=0), seed=0)
    assert 0 < rec.duration < 36.0 or rec.store.done           # it shows the first chunk at once
    deadline = time.monotonic() + 60
    while not rec.store.done and time.monotonic() < deadline:
        time.sleep(0.1)
    assert rec.store.done and rec.store.error is None
    assert rec.duration == pytest.approx(36.0) and rec.schemes == tuple(SCHEMES)
    with h5py.File(dataset_run_dir / "run.h5") as f:           # rotsins run, same scenario and seed
        for t in (0.0, 20.0, 36.0):
            i, e = int(t * 200), rec.epoch(t)
            np.testing.assert_array_equal(e.q_nb, f["truth/q_nb"][i])
            np.testing.assert_array_equal(e.mount, f["truth/mount"][i])
            assert e.turntable == f["truth/turntable_angle"][i]
            for s in rec.schemes:
                np.testing.assert_array_equal(e.nav[s], f[f"nav/{s}/q_nb"][i])


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


# ---- bad input: one line, exit 2 ---------------------------------------------------------------

def test_not_a_run_nor_a_dataset(tmp_path, capsys):
    assert "not a run directory" in view_error(capsys, tmp_path)
    (tmp_path / "INCOMPLETE").write_text("")                  # an interrupted rotsins run
    assert "the run did not finish" in view_error(capsys, tmp_path)
    (tmp_path / "INCOMPLETE").unlink()
    text = tmp_path / "notes.h5"
    text.write_text("these are notes, not HDF5\n")
    assert "not a readable HDF5 file" in view_error(capsys, text)
    assert "no such run directory or dataset file" in view_error(capsys, tmp_path / "absent.h5")
    other = tmp_path / "other.h5"
    with h5py.File(other, "w") as f:
        f["x"] = np.zeros(3)
    assert "not a rotsins-mj dataset" in view_error(capsys, other)


def test_corrupt_hdf5(dataset_run_dir, tmp_path, capsys):
    data = (dataset_run_dir / "run.h5").read_bytes()
    bad = tmp_path / "truncated.h5"
    bad.write_bytes(data[: len(data) // 2])
    line = view_error(capsys, bad)
    assert str(bad) in line and ("corrupt" in line or "not a readable HDF5 file" in line)


def test_port_in_use(run_dir):
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen()
        port = s.getsockname()[1]
        line = one_error_line(rotsins("view", run_dir, "--port", port))
    assert f"--port {port}: already in use" in line
    assert "allowed 1 to 65535" in rotsins("view", run_dir, "--port", 70000).stderr


# ---- the page in a real browser ----------------------------------------------------------------

def _turntable_mask(img):
    """Pixels of the turntable's orange (lit or shaded: hue kept, brightness free)."""
    r, g, b = (img[..., k].astype(int) for k in range(3))
    return (r > 120) & (r - b > 90) & (g > 0.35 * r) & (g < 0.75 * r)


@pytest.mark.browser
def test_view_in_headless_chromium(run_dir, tmp_path):
    from playwright.sync_api import sync_playwright

    proc = subprocess.Popen(ROTSINS + ["view", str(run_dir)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    try:
        line = proc.stdout.readline()
        m = re.search(r"http://127\.0\.0\.1:(\d+)/", line)
        assert m, (line, proc.stderr.read() if proc.poll() is not None else "")
        url, origin = m.group(0), f"127.0.0.1:{m.group(1)}"
        requests = []
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=browser_path(), args=BROWSER_ARGS)
            page = browser.new_page(viewport={"width": 1000, "height": 700})
            page.route("**/*", lambda route: (requests.append(route.request.url),
                                             route.continue_() if origin in route.request.url else route.abort()))
            page.on("websocket", lambda ws: requests.append(ws.url))
            page.goto(url)
            page.wait_for_selector("canvas", timeout=30_000)
            slider = page.locator("[role=slider]").first
            slider.wait_for(timeout=30_000)
            shot1 = _wait_for_scene(page, tmp_path / "t0.png")
            assert float(slider.get_attribute("aria-valuemax")) == pytest.approx(36.0)
            assert page.get_by_text("level errors (arcsec)").count() == 1    # error charts
            # canvas not blank: many distinct colours where the 3-D scene is drawn
            scene = shot1[:, :SCENE_W]
            assert len(np.unique(scene.reshape(-1, 3), axis=0)) > 200 and scene.std() > 20
            mask = _turntable_mask(shot1)
            assert mask.sum() > 100, "the turntable's orange is not on the page"
            # move the slider to the end of the run; the readout and the model follow
            slider.focus()
            page.keyboard.press("End")
            page.get_by_text("t = 0:00:36.00").wait_for(timeout=15_000)
            time.sleep(1.0)
            shot2 = iio.imread(page.screenshot(path=str(tmp_path / "t36.png")))[..., :3]
            browser.close()
        ys, xs = np.nonzero(mask)
        box = (slice(max(ys.min() - 120, 0), ys.max() + 120), slice(max(xs.min() - 160, 0), min(xs.max() + 160, SCENE_W)))
        diff = np.abs(shot1[box].astype(int) - shot2[box].astype(int)).sum(-1)
        assert (diff > 60).sum() > 500, "the model did not move with the slider"
        # offline: the browser reached nothing but the local server
        assert requests and all(origin in u or u.startswith(("data:", "blob:")) for u in requests), \
            sorted({u.split("/")[2] if "//" in u else u[:30] for u in requests})
    finally:
        proc.terminate()
        proc.wait(timeout=10)


def _wait_for_scene(page, path, timeout=40.0):
    """Screenshots until the model (its turntable's colour) is drawn and the scene has stopped
    changing (it fades in); returns the last one (RGB)."""
    t_end = time.monotonic() + timeout
    last = None
    while True:
        img = iio.imread(page.screenshot(path=str(path)))[..., :3]
        drawn = _turntable_mask(img).sum() > 100
        if drawn and last is not None and np.abs(img[:, :SCENE_W].astype(int) - last[:, :SCENE_W]).max() < 8:
            return img
        if time.monotonic() > t_end:
            return img
        last = img
        time.sleep(0.5)


#: Every chart of the page, read from the uPlot instances viser registers for its own tests
#: (window.__viserTestpoints.uplots): title, series labels, x, y series (NaN as null), y scale.
CHARTS_JS = """() => Object.values((window.__viserTestpoints || {}).uplots || {}).map(({chart}) => ({
    title: (chart.root.querySelector('.u-title') || {}).textContent || '',
    labels: chart.series.map(s => s.label),
    x: Array.from(chart.data[0]),
    ys: chart.data.slice(1).map(d => Array.from(d, v => Number.isFinite(v) ? v : null)),
    y: [chart.scales.y.min, chart.scales.y.max]}))"""


def _charts(page, n, timeout=60.0, until=None):
    """The page's n charts once all are drawn (CHARTS_JS), by title, those ``until`` names each
    with x values reaching its time, s (a chart is drawn before its data has all arrived on a
    loaded machine)."""
    t_end = time.monotonic() + timeout
    while True:
        charts = {c["title"]: c for c in page.evaluate(CHARTS_JS)}
        if (len(charts) >= n and all(charts[t]["x"] and charts[t]["x"][-1] >= t_end_s for t, t_end_s in (until or {}).items() if t in charts)) or time.monotonic() > t_end:
            return charts
        time.sleep(0.5)


def readout(page, text):
    """Whether a paragraph of the page (the playback readout is one) holds ``text``, read from
    the DOM itself."""
    return page.evaluate("t => Array.from(document.querySelectorAll('p')).some(p => p.textContent.includes(t))", text)


def wait_readout(page, text, timeout=60.0):
    """Wait until a paragraph of the page holds ``text``."""
    t_end = time.monotonic() + timeout
    while not readout(page, text):
        assert time.monotonic() < t_end, (text, page.locator("p").all_inner_texts())
        time.sleep(0.25)


def _now_at(chart):
    """Where a chart's "now" line (its last series) rises: the playback time it shows, s."""
    return chart["x"][int(np.argmax(chart["ys"][-1]))]


@pytest.mark.browser
def test_aligned_run_charts_in_two_tabs(aligned_run):
    """The page of an aligned run in headless Chromium: every navigation-error chart holds, in
    the browser's own uPlot instance, each scheme's line (the evaluation's finite values, all
    after the navigation starts; the alignment a gap) and a finite y scale holding them all (uPlot's
    auto range of a series with NaN is NaN: no axis, no line). Two tabs keep their own playback:
    a jump in the first leaves the second, opened after it, at t = 0, and the first where it was."""
    from playwright.sync_api import sync_playwright
    from rotsins_mj.viewer.panels import ERROR_CHARTS

    sc, out, _ = aligned_run
    series = open_recording(out).info.evaluation              # evaluation.h5 as the viewer reads it
    jump = round(sc.nav_start + 18.0, 2)                      # the navigation (36 s) half run
    proc = subprocess.Popen(ROTSINS + ["view", str(out)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        line = proc.stdout.readline()
        m = re.search(r"http://127\.0\.0\.1:\d+/", line)
        assert m, (line, proc.stderr.read() if proc.poll() is not None else "")
        with sync_playwright() as pw:
            browser = pw.chromium.launch(executable_path=browser_path(), args=BROWSER_ARGS)
            a = browser.new_page(viewport={"width": 1000, "height": 700})
            a.goto(m.group(0), timeout=120_000)
            charts = _charts(a, 2 + len(ERROR_CHARTS), until={title: max(v[-1, 0] for v in series.values()) for title, _ in ERROR_CHARTS})
            for title, cols in ERROR_CHARTS:
                c = charts[title]
                assert NAV_STARTS in c["labels"]
                lo, hi = c["y"]
                assert lo is not None and hi is not None and lo < hi, (title, c["y"])
                x = np.array(c["x"])
                for j, (scheme, (col, scale, _)) in enumerate((s, cs) for s in series for cs in cols):
                    y = np.array([np.nan if v is None else v for v in c["ys"][j]])
                    t_ev, want = series[scheme][:, 0], series[scheme][:, col] / scale
                    np.testing.assert_allclose(y[np.searchsorted(x, t_ev)], want, rtol=1e-12)   # NaN where NaN
                    assert np.isfinite(y).sum() > 10 and x[np.isfinite(y)].min() >= sc.nav_start - 1.0
                    assert lo <= np.nanmin(y) and np.nanmax(y) <= hi
            assert _now_at(charts["level errors (arcsec)"]) == 0.0
            a.get_by_label("jump to (s)").fill(str(jump))
            a.get_by_role("button", name="Jump").click()
            wait_readout(a, f"({jump:.2f} s)", 30)
            wait_readout(a, "ghosts west of the vehicle", 30)
            b = browser.new_page(viewport={"width": 1000, "height": 700})
            b.goto(m.group(0), timeout=120_000)
            wait_readout(b, "(0.00 s)", 60)
            wait_readout(b, "ghosts: none while the self-alignment runs", 30)
            assert _now_at(_charts(b, 2 + len(ERROR_CHARTS))["level errors (arcsec)"]) == 0.0
            time.sleep(1.0)                                    # a shared state would have reached a by now
            assert readout(a, f"({jump:.2f} s)") and not readout(a, "(0.00 s)")
            assert _now_at(_charts(a, 2 + len(ERROR_CHARTS))["level errors (arcsec)"]) == pytest.approx(jump, abs=1.0)
            browser.close()
    finally:
        proc.terminate()
        proc.wait(timeout=10)
