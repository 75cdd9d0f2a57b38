"""The viewer's GUI: playback controls, view settings, uPlot charts and the run's information.

Charts carry a vertical "now" line at the playback time and, after a self-alignment, one where
the navigation starts, the alignment's phase left of it (see :func:`with_lines`). The navigation
errors are NaN during the alignment (no scheme navigates yet): those charts get a y range fixed
from their finite data (:func:`y_range`), since uPlot's own range of a series holding NaN is NaN
(no axis, no line); the NaN points are left out of the line, a gap over the alignment. Truth motion is
charted over a window around the playback time (2 min to the whole run), read from the recording
on demand at about WINDOW_POINTS samples; navigation errors over the whole run from the (thinned)
evaluation series. Engineering units (deg, arcsec, arcmin) are applied here, at the edge, through
:mod:`rotsins_mj.units`.
"""

import numpy as np
import viser
import viser.uplot as up

from .. import units
from ..nav.schemes import SCHEMES

SPEEDS = ("0.1", "0.25", "0.5", "1", "2", "5", "10", "30", "100", "300", "1000", "3000", "10000")
MOUNT_GAINS = ("1", "100", "1000", "10000", "100000")
GHOST_GAINS = ("1", "100", "1000", "10000", "100000")
#: Truth-motion chart windows around the playback time: label -> width, s (None: the whole run).
WINDOWS = {"2 min": 120.0, "20 min": 1200.0, "2 h": 7200.0, "whole run": None}
WINDOW_POINTS = 600
NAV_STARTS = "navigation starts (self-alignment before)"
_AXIS_COLOURS = ("#d62728", "#2ca02c", "#1f77b4", "#9467bd")
#: Navigation error charts: title, [(evaluation column, scale to engineering unit, label)].
ERROR_CHARTS = (
    ("level errors (arcsec)", [(1, units.ARCSEC, "roll"), (2, units.ARCSEC, "pitch")]),
    ("heading error (arcmin)", [(3, units.ARCMIN, "heading")]),
    ("velocity errors (m/s)", [(4, 1.0, "vE"), (5, 1.0, "vN")]),
    ("position errors (m)", [(6, 1.0, "north"), (7, 1.0, "east")]),
)


def clock(t):
    """t (s) -> 'h:mm:ss.ss'."""
    h, rem = divmod(float(t), 3600.0)
    m, s = divmod(rem, 60.0)
    return f"{int(h)}:{int(m):02d}:{s:05.2f}"


def with_lines(x, ys, times):
    """Chart data with a vertical line at each x = t of ``times``: (x', *ys', *lines), three
    points inserted at each t.

    A line series runs along the bottom of the data range and rises to its top at its t (uPlot
    draws no gaps in the float arrays viser sends), the other series are interpolated at each t.
    """
    finite = np.concatenate([y[np.isfinite(y)] for y in ys] + [np.zeros(1)])
    x2, ys2, peaks = np.asarray(x, float), list(ys), []
    for t in times:
        k = int(np.searchsorted(x2, t))
        ys2 = [np.insert(y, k, [np.interp(t, x2, y)] * 3) for y in ys2]
        x2 = np.insert(x2, k, [t, t, t])
        peaks = [p + 3 if p >= k else p for p in peaks] + [k + 1]
    lines = []
    for p in peaks:
        line = np.full(len(x2), finite.min())
        line[p] = finite.max()
        lines.append(line)
    return (x2, *ys2, *lines)


def y_range(ys, pad=0.05):
    """(lo, hi) of the finite values of the series ``ys``, widened by ``pad`` of the span on each
    side ((-1, 1) about the value if they span nothing, (-1, 1) if none is finite)."""
    finite = np.concatenate([np.asarray(y, float).ravel() for y in ys] + [np.zeros(0)])
    finite = finite[np.isfinite(finite)]
    if not len(finite):
        return (-1.0, 1.0)
    lo, hi = float(finite.min()), float(finite.max())
    margin = pad * (hi - lo) if hi > lo else max(abs(lo), 1.0)
    return (lo - margin, hi + margin)


class Chart:
    """A uPlot chart of y series over x (s) with the "now" line; ``show(x, ys, t)`` sets its data,
    ``move(t)`` moves the line only, and only once it has moved a pixel or so (1/500 of the x
    span): a whole-run chart is a few hundred kB, not to be sent 25 times a second.
    ``nav_start`` (s, > 0 after a self-alignment) adds a fixed line there, where it lies within
    the data's x range. ``y_lim`` (lo, hi) fixes the y range (else uPlot's auto range)."""

    def __init__(self, gui, title, labels, colours, x_label="t (s)", nav_start=0.0, y_lim=None):
        self.nav_start = nav_start
        marks = (up.Series(label=NAV_STARTS, stroke="#000000", width=1.0, dash=[4, 4]),) if nav_start else ()
        scales = {"x": up.Scale(time=False)}
        if y_lim is not None:
            scales["y"] = up.Scale(auto=False, range=tuple(y_lim))
        series = (up.Series(label=x_label),
                  *(up.Series(label=lab, stroke=c, width=1.5) for lab, c in zip(labels, colours)),
                  *marks, up.Series(label="now", stroke="#888888", width=1.0))
        self.n = len(labels) + len(marks)
        self.handle = gui.add_uplot(data=(np.zeros(2),) * (self.n + 2), series=series, title=title,
                                    scales=scales, aspect=1.6,
                                    legend=up.Legend(show=True))
        self.x, self.ys, self.t = None, None, None

    def show(self, x, ys, t):
        self.x, self.ys, self.t = x, ys, t
        mark = []
        if self.nav_start:                    # within the range, else parked at its left edge
            mark = [self.nav_start if len(x) and x[0] <= self.nav_start <= x[-1] else (x[0] if len(x) else 0.0)]
        self.handle.data = with_lines(x, ys, [*mark, t])

    def move(self, t):
        if self.x is None or not len(self.x):
            return
        if abs(t - self.t) * 500 >= max(self.x[-1] - self.x[0], 1e-9):
            self.show(self.x, self.ys, t)


class Panels:
    """All GUI elements, grouped in folders. Callbacks are wired by the app."""

    def __init__(self, api, recording):
        gui = api.gui
        rec = recording
        self.nav_start = rec.info.nav_start                  # before it, the self-alignment
        self.axes = rec.axes
        with gui.add_folder("Playback"):
            self.play = gui.add_button("Play", icon=viser.Icon.PLAYER_PLAY)
            self.time = gui.add_slider("time (s)", min=0.0, max=max(rec.duration, 1e-3),
                                       step=_slider_step(rec.duration), initial_value=0.0)
            self.speed = gui.add_dropdown("speed (x real time)", SPEEDS, initial_value="1")
            self.jump_to = gui.add_number("jump to (s)", initial_value=0.0, min=0.0, step=0.01)
            self.jump = gui.add_button("Jump")
            self.readout = gui.add_markdown("")
            self.status = gui.add_markdown("")
        with gui.add_folder("View"):
            self.mount_gain = gui.add_dropdown("mount deflection x", MOUNT_GAINS, initial_value="1000")
            self.ghost_gain = gui.add_dropdown("ghost error x", GHOST_GAINS, initial_value="1000")
            self.triads = gui.add_checkbox("triads n, b, s", initial_value=True)
            self.ghosts = gui.add_checkbox("ghosts", initial_value=bool(rec.schemes))
        with gui.add_folder("Truth motion"):
            self.window_len = gui.add_dropdown("chart window", tuple(WINDOWS), initial_value="2 min")
            self.swing = Chart(gui, "swing table (deg)", ("roll", "pitch", "yaw"), _AXIS_COLOURS,
                               nav_start=self.nav_start)
            self.turn = Chart(gui, "turntable", _turn_labels(rec.axes), (_AXIS_COLOURS * 2)[2:2 + 2 * len(rec.axes)],
                              nav_start=self.nav_start)
        self.errors = []
        ev = rec.info.evaluation
        if ev:
            with gui.add_folder("Navigation errors"):
                for title, cols in ERROR_CHARTS:
                    labels = [f"{s} {lab}" for s in ev for _, _, lab in cols]
                    colours = [_shade(SCHEMES[s].colour if s in SCHEMES else "#888888", j)
                               for s in ev for j in range(len(cols))]
                    ys = [ev[s][:, c] / scale for s in ev for c, scale, _ in cols]
                    chart = Chart(gui, title, labels, colours, nav_start=self.nav_start, y_lim=y_range(ys))
                    chart.show(ev[next(iter(ev))][:, 0], ys, 0.0)
                    self.errors.append(chart)
        with gui.add_folder("Run", expand_by_default=False):
            gui.add_markdown(run_markdown(rec))
        self.shown = None             # (width, start, end) of the window the charts hold, s

    def show_motion(self, rec, t):
        """Re-read the truth-motion window when its width changes, when t has moved a quarter of
        it from its middle, or when a live run has grown into it; else move the now line only."""
        width = WINDOWS[self.window_len.value] or rec.duration
        t0 = max(0.0, min(t - width / 2, rec.duration - width))
        end = min(t0 + width, rec.duration)
        held = self.shown
        if held is None or held[0] != width or abs(held[1] - t0) > width / 4 or end > held[2]:
            w = rec.window(t0, t0 + width, WINDOW_POINTS)
            self.shown = (width, t0, end)
            self.swing.show(w["t"], [w["roll"] / units.DEG, w["pitch"] / units.DEG, w["yaw"] / units.DEG], t)
            self.turn.show(w["t"], [*(w["turntable"].T / units.DEG), *(w["rate"].T / units.DEG)], t)
        else:
            self.swing.move(t)
            self.turn.move(t)

    def show_errors_now(self, t):
        for c in self.errors:
            c.move(t)

    def show_readout(self, epoch, mount_gain, ghosts=None, ghost_gain=1.0):
        """The playback time, turntable, mount and, with ``ghosts`` ({scheme: drawn}), which
        schemes' ghosts stand west of the vehicle and which have no estimate at this epoch."""
        m = epoch.mount
        aligning = epoch.t < self.nav_start
        self.readout.content = (
            f"**t = {clock(epoch.t)}** ({epoch.t:.2f} s)"
            f"{f', self-alignment (navigation from {clock(self.nav_start)})' if aligning else ''}  \n"
            f"turntable {turntable_text(epoch.turntable, self.axes, 3)}  \n"
            f"mount deflection {m[0] * 1e6:.1f}, {m[1] * 1e6:.1f}, {m[2] * 1e6:.1f} um; "
            f"{m[3] / units.ARCSEC:.1f}, {m[4] / units.ARCSEC:.1f}, {m[5] / units.ARCSEC:.1f} arcsec "
            f"(its change since t = 0 drawn x{mount_gain:g})"
            + (f"  \n{ghost_text(ghosts, ghost_gain, aligning)}" if ghosts else ""))


def ghost_text(drawn, gain, aligning):
    """The readout's line on the ghosts, from {scheme: drawn}."""
    shown = [s for s, d in drawn.items() if d]
    if not shown:
        return "ghosts: none while the self-alignment runs" if aligning else "ghosts: none drawn"
    rest = [s for s, d in drawn.items() if not d]
    return (f"ghosts west of the vehicle, error x{gain:g}: {', '.join(shown)}"
            + (f"; no estimate now: {', '.join(rest)}" if rest else ""))


def _turn_labels(axes):
    """The turntable chart's series: each axis's angle, then each axis's rate."""
    if len(axes) == 1:
        return ("angle (deg)", "rate (deg/s)")
    return (*(f"{a} angle (deg)" for a in axes), *(f"{a} rate (deg/s)" for a in axes))


def turntable_text(angles, axes, digits):
    """The turntable's angles (k,) rad as text in deg: '12.000 deg', or 'z 12.000, x 3.000 deg'."""
    deg = np.rad2deg(np.asarray(angles, float))
    if len(axes) == 1:
        return f"{deg[0]:.{digits}f} deg"
    return ", ".join(f"{a} {d:.{digits}f}" for a, d in zip(axes, deg)) + " deg"


def run_markdown(rec):
    """The run's scenario, error parameters and summary table as markdown."""
    i = rec.info
    lines = [f"**{i.name}**, {rec.duration / 3600:.4g} h, seed {i.seed}"
             + (f"; self-alignment for the first {i.nav_start / 3600:g} h, the schemes navigate after it"
                if i.nav_start else ""), ""]
    s = i.summary
    if s and "schemes" in s:
        keys = list(dict.fromkeys(k for v in s["schemes"].values() for part in ("max_abs", "final")
                                  for k in v.get(part, {})))                # summary.json's own order
        lines += ["| scheme | | " + " | ".join(keys) + " |", "|---|---|" + "---|" * len(keys)]
        for name, v in s["schemes"].items():
            for part in ("max_abs", "final"):
                vals = [_fmt(v.get(part, {}).get(k)) for k in keys]
                lines.append(f"| {name} | {part} | " + " | ".join(vals) + " |")
        lines.append("")
    lines += ["scenario:", "```toml", i.scenario_toml.strip(), "```", "error parameters:", "```toml",
              i.errors_toml.strip() or "(none recorded)", "```"]
    return "\n".join(lines)


def _fmt(v):
    return "" if v is None else f"{v:.4g}" if isinstance(v, (int, float)) else str(v)


def _slider_step(duration):
    """A slider step that gives at most about 100000 positions over the run, at least 0.01 s."""
    return float(max(0.01, 10 ** np.ceil(np.log10(max(duration, 1e-9) / 1e5))))


def _shade(hex_colour, j):
    """The scheme's colour for its first series, lighter for the next ones."""
    rgb = np.array([int(hex_colour[k:k + 2], 16) for k in (1, 3, 5)])
    rgb = rgb + (255 - rgb) * min(0.45 * j, 0.9)
    return "#" + "".join(f"{int(c):02x}" for c in rgb)
