"""``rotsins view``: the viser server, its port, and the playback loop that poses the scene.

viser moves silently to the next port when the one asked for is taken; here a port given with
--port is checked first and the server refused if it did not get it, and without --port a free
port is taken from the system. The URL is printed on one line, then the loop runs in the calling
thread until interrupted: about 25 frames a second, each one epoch read from the recording.

Every browser tab is a client of its own (viser's ClientHandle): it gets its own scene, panels
and playback state (time, playing, speed) when it connects (``on_client_connect``), so a jump or
a play in one tab moves nothing in another, and a tab opened later starts at t = 0.
"""

import contextlib
import errno
import io
import socket
import threading
import time

import mujoco
import numpy as np
import tomli_w
import viser

from ..pipeline import default_navigation, error_models, feed, ideal_chunks, Pipeline
from ..refusal import UserError
from .panels import Panels
from .pose import Poser, rig_of
from .scene import FrameAxes, Ghost, ModelScene, add_enu_axes
from .recording import LiveStore, Recording, RunInfo, open_recording

FRAME_S = 0.04              # wall time between frames, s
CHART_S = 0.3               # wall time between chart updates while playing, s: charts are the
                            # big messages, and a browser sent more than it can draw falls behind
CAMERA_AT = (0.30, -2.44, 1.70)            # m, ENU: the browser's first view, from the south: the vehicle
                                        # right of the row of ghosts, both left of the GUI panel
CAMERA_LOOK_AT = (-0.15, 0.0, 0.75)
LIVE_KEEP = 10              # live runs keep every 10th epoch (20 Hz at 200 Hz)


def _in_use(host, port):
    return UserError(f"--port {port}: already in use on {host} (choose another port, or leave --port out "
                     "to take a free one)")


def _bind_check(host, port):
    """Bind (host, port) as the server will (SO_REUSEADDR); returns the port bound."""
    try:
        infos = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)
    except socket.gaierror as exc:
        raise UserError(f"--host {host}: not a host name or address here ({exc.strerror})") from None
    family, _, _, _, addr = infos[0]
    with socket.socket(family, socket.SOCK_STREAM) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            s.bind(addr)
        except OSError as exc:
            if exc.errno == errno.EADDRINUSE:
                raise _in_use(host, port) from None
            raise UserError(f"--host {host} --port {port}: cannot listen there ({exc.strerror})") from None
        return s.getsockname()[1]


def start_server(host="127.0.0.1", port=None):
    """A ViserServer on exactly ``port`` (UserError if taken), or on a free port if None."""
    want = _bind_check(host, 0 if port is None else port)
    with contextlib.redirect_stdout(io.StringIO()):     # viser's banner; the caller prints the URL
        server = viser.ViserServer(host=host, port=want, verbose=False)
    if server.get_port() != want:           # taken between the check and the start
        server.stop()
        raise _in_use(host, want)
    return server


class Viewer:
    """The scene and panels of one recording, and the playback state (time, playing, speed), on
    ``api``: a viser ClientHandle (one browser tab's own scene and GUI) or a ViserServer (every
    tab's)."""

    def __init__(self, api, recording, rig):
        self.api, self.rec, self.rig = api, recording, rig
        self.poser = Poser(rig)
        sc = api.scene
        self.model = ModelScene(sc, rig.model)
        add_enu_axes(sc)
        self.b = FrameAxes(sc, "/triad_b", "b (vehicle)", 0.35)
        self.s = FrameAxes(sc, "/triad_s", "s (IMU)", 0.2)
        self.ghosts = {name: Ghost(sc, rig.model, rig.body_vehicle, name, k)
                       for k, name in enumerate(recording.schemes)}
        self.mount_ref = recording.epoch(0.0).mount
        self.p = Panels(api, recording)
        self.t, self.playing, self.dirty = 0.0, False, True
        self._charts_at = -np.inf
        self._wire()

    def _wire(self):
        p = self.p

        @p.play.on_click
        def _(_):
            if not self.playing and self.t >= self.rec.duration:
                self.t = 0.0
            self._set_playing(not self.playing)

        @p.time.on_update
        def _(event):
            if event.client is not None:            # moved by a user, not by the playback
                self.t, self.dirty = float(p.time.value), True

        @p.jump.on_click
        def _(_):
            self.t, self.dirty = float(np.clip(p.jump_to.value, 0.0, self.rec.duration)), True

        for h in (p.mount_gain, p.ghost_gain, p.triads, p.ghosts, p.window_len):
            h.on_update(lambda _: setattr(self, "dirty", True))

    def _set_playing(self, playing):
        self.playing = playing
        self.p.play.label = "Pause" if playing else "Play"
        self.p.play.icon = viser.Icon.PLAYER_PAUSE if playing else viser.Icon.PLAYER_PLAY

    def show(self):
        """Pose everything at the playback time."""
        p, rec = self.p, self.rec
        e = rec.epoch(self.t)
        gain_m, gain_g = float(p.mount_gain.value), float(p.ghost_gain.value)
        d = self.poser.pose(e, gain_m, self.mount_ref)
        rig = self.rig
        with self.api.atomic():
            self.model.update(d)
            case = d.xpos[rig.body_vehicle]
            self.b.set(case, d.xquat[rig.body_vehicle])
            q_s = np.zeros(4)
            mujoco.mju_mat2Quat(q_s, d.site_xmat[rig.site_imu])
            self.s.set(d.site_xpos[rig.site_imu], q_s)
            for f in (self.b.frame, self.s.frame):
                f.visible = p.triads.value
            drawn = {name: g.set(case, e.q_nb, e.nav[name], gain_g, shown=p.ghosts.value)
                     for name, g in self.ghosts.items()}
            if p.time.value != round(e.t, 6):
                p.time.value = min(max(round(e.t, 6), p.time.min), p.time.max)
            p.show_readout(e, gain_m, drawn, gain_g)
            now = time.perf_counter()
            if not self.playing or now - self._charts_at >= CHART_S:
                self._charts_at = now
                p.show_motion(rec, e.t)
                p.show_errors_now(e.t)

    def step(self, dt):
        """Advance the playback by ``dt`` s of wall time and pose the scene if anything changed."""
        if self.playing:
            self.t += dt * float(self.p.speed.value)
            if self.t >= self.rec.duration:
                self.t = self.rec.duration
                if self.rec.store.done:                     # not a live run still going
                    self._set_playing(False)
            self.dirty = True
        if self.p.time.max < self.rec.duration:            # a live run grows
            self.p.time.max = self.rec.duration
        if self.rec.store.error and not self.p.status.content:
            self.p.status.content = f"**The live run stopped:** {self.rec.store.error}"
        if self.dirty:
            self.dirty = False
            self.show()


class Session:
    """A Viewer per connected browser tab, built when it connects and dropped when it leaves, and
    the playback loop that steps them all."""

    def __init__(self, server, recording, rig):
        self.server, self.rec, self.rig = server, recording, rig
        server.initial_camera.position = CAMERA_AT
        server.initial_camera.look_at = CAMERA_LOOK_AT
        self.views = {}
        self.lock = threading.Lock()
        server.on_client_connect(self._connect)
        server.on_client_disconnect(self._disconnect)

    def _connect(self, client):
        view = Viewer(client, self.rec, self.rig)
        view.show()
        with self.lock:
            if client.client_id in self.server.get_clients():     # not gone while being built
                self.views[client.client_id] = view

    def _disconnect(self, client):
        with self.lock:
            self.views.pop(client.client_id, None)

    def run(self, stop=None):
        """The playback loop; returns when ``stop`` (a threading.Event) is set."""
        stop = stop or threading.Event()
        last = time.perf_counter()
        while not stop.is_set():
            now = time.perf_counter()
            with self.lock:
                views = list(self.views.values())
            for view in views:
                view.step(now - last)
            last = now
            stop.wait(FRAME_S)


def live_recording(scenario, seed):
    """A Recording of ``scenario`` simulated and navigated now, in a background thread."""
    models = error_models(scenario, seed)
    schemes = scenario.schemes

    def run(store):
        feed(ideal_chunks(scenario, models), Pipeline([store], models.sensors, default_navigation(scenario, schemes), models.compensation))

    store = LiveStore(scenario, run, schemes, LIVE_KEEP)
    info = RunInfo(name=scenario.name, seed=seed, scenario_toml=scenario.to_toml(),
                   errors_toml=tomli_w.dumps(models.resolved))
    while store.n == 0 and not store.done:          # the first chunk, to have an epoch to show
        time.sleep(0.05)
    if store.error:
        raise UserError(store.error)
    return Recording(store, info), models.rig


def serve(source, host="127.0.0.1", port=None, live=False, hours=None, alignment_hours=None, seed=0, out=print):
    """Open ``source`` (a run directory or dataset file; with ``live`` a scenario, simulated and
    navigated now), start the server, print its URL with ``out`` and play until interrupted.
    Bad input fails before the server starts."""
    if live:
        from .. import scenario
        sc = scenario.load(source, hours=hours, alignment_hours=alignment_hours)
        server = start_server(host, port)
        recording, rig = live_recording(sc, seed)
    else:
        recording = open_recording(source)
        rig = rig_of(recording.info, source)
        server = start_server(host, port)
    try:
        session = Session(server, recording, rig)
        out(f"rotsins view: serving {recording.info.name} at http://{_url_host(host)}:{server.get_port()}/")
        session.run()
    finally:
        server.stop()


def _url_host(host):
    return f"[{host}]" if ":" in host else host
