"""A run's summary (JSON), report (Markdown) and figures (PNG), in engineering units.

The quantities are the vehicle's errors of evaluation.track.TRACK_COLUMNS; each is reported in the unit
of the paper's Table 1 and figures (attitude in arcsec, heading in arcmin, velocity in m/s,
position in metres and the horizontal error in nautical miles), converted here with units.
"""

import textwrap

import numpy as np

from .. import units
from ..io.atomic import write_atomic
from ..io.calibration_file import recorded
from ..nav.schemes import SCHEMES
from ..sensors.error_models import SCHEMA

#: (summary key, label, unit, SI -> unit divisor), in TRACK_COLUMNS order.
FIELDS = (("roll_arcsec", "roll", "arcsec", units.ARCSEC),
          ("pitch_arcsec", "pitch", "arcsec", units.ARCSEC),
          ("heading_arcmin", "heading", "arcmin", units.ARCMIN),
          ("vel_east_mps", "east velocity", "m/s", 1.0),
          ("vel_north_mps", "north velocity", "m/s", 1.0),
          ("pos_north_m", "north position", "m", 1.0),
          ("pos_east_m", "east position", "m", 1.0),
          ("pos_nmi", "horizontal position", "nmi", units.NMI))
#: The integrated frame's attitude error, the columns after FIELDS' (plotted, not tabled: the
#: summary has their maxima as integrated_frame_max_arcsec).
FRAME_FIELDS = (("phi_E", "east tilt", "arcsec", units.ARCSEC),
                ("phi_N", "north tilt", "arcsec", units.ARCSEC),
                ("phi_U", "heading", "arcmin", units.ARCMIN))
PLOT_FIELDS = FIELDS + FRAME_FIELDS
ENVELOPE_BINS = 1000    # a figure's time axis is about 850 pixels wide (9 in at 110 dpi)
COINCIDE = 2e-3         # curves closer than this fraction of a panel's span are less than a pixel apart
MOTION_ZOOM_S = 120.0   # the motion figure's short window, where the swing's periods (7 to 75 s) show
MOTION_BAND_S = 90.0    # the motion figure's envelope: lowest to highest per this many seconds (> 75 s)
WEAK = 0.5              # an alignment estimate whose 1-sigma ends above this fraction of its first
AXIS_COLOURS = ("tab:red", "tab:purple", "tab:brown")    # the sensor axes x, y, z: none a scheme's colour
ATTITUDE_NOTE = ("The vehicle's attitude error holds the mount's deflection (the shock absorber's tilt under the "
                 "swing), which no scheme sees and the linear model does not predict: the linear model is drawn on "
                 "frame.png, the attitude of the frame each scheme integrates.")


def _block(values):
    return {k: (None if v != v else float(v) / s) for (k, _, _, s), v in zip(FIELDS, values)}


def summary(scenario, seed, ideal, tracks, wall_s, off=(), stopped=None, linear=None, alignment=None,
            calibration=None):
    """The run's summary.json content; NaN (a result unavailable at the end) becomes null.

    ``max_abs`` and ``final`` are the vehicle's errors: its attitude error holds the mount's
    deflection, which no scheme sees. ``integrated_frame_max_arcsec`` is the maximum attitude
    error of the frame the scheme integrates (improved: the IMU; the conventional ones:
    s Rz(-alpha_m), the IMU turned back by the measured angle), the navigation proper.
    ``stopped_at_s`` is when a scheme could not navigate on (an encoder that failed), or None.
    ``linear_max_abs`` is the linear model's prediction of ``max_abs`` ({scheme: Track rows} in
    ``linear``), from the run's constant errors, from the navigation's start; None where not given.
    ``alignment`` ({scheme: its Aligned initialiser}, the biases its increments hold) adds the
    self-alignment's outcome (alignment_summary). ``hours`` is the navigation's time, after the alignment.
    ``unit_seed`` and ``calibration`` (the file and its sha256, or None: io.calibration_file.recorded)
    say which unit was simulated and what compensated its increments."""
    out = {"scenario": scenario.name, "hours": (scenario.duration - scenario.nav_start) / units.HOUR, "seed": seed,
           "ideal": ideal,
            "off": sorted(off), **recorded(calibration, scenario.unit.seed),
            "wall_s": wall_s, "speed_x_real_time": scenario.duration / wall_s,
            "schemes": {name: {"max_abs": _block(t.max_abs), "final": _block(t.final),
                               "stopped_at_s": (stopped or {}).get(name),
                               "linear_max_abs": linear_max(linear[name]) if linear and name in linear else None,
                               "integrated_frame_max_arcsec": dict(zip(("phi_E", "phi_N", "phi_U"),
                                                                       (t.frame_max / units.ARCSEC).tolist()))}
                        for name, t in tracks.items()}}
    if alignment is not None:
        out["alignment"] = alignment_summary(scenario, *alignment)
    return out


def alignment_summary(scenario, inits, drawn):
    """The self-alignment's outcome per scheme ({name: its Aligned initialiser}), each aligned on
    its own increments: the attitude error of the frame it integrates at the end (arcsec, E, N, U
    in n; where it starts), the filter's 1-sigma there, and the estimated gyro drifts (deg/h) and
    accelerometer biases (micro-g) against the drawn ones, ``drawn`` (gyro (3,) rad/s, accel (3,)
    m/s^2: what the increments it aligns on hold, a calibration's estimates taken out), in the
    IMU's axes (s); None for a scheme whose alignment never finished."""
    al = scenario.alignment
    enu = lambda v: dict(zip(("phi_E", "phi_N", "phi_U"), (np.asarray(v) / units.ARCSEC).tolist()))

    def est(e, d, sig, unit):
        return {"estimated": (np.asarray(e) / unit).tolist(), "drawn": (np.asarray(d) / unit).tolist(),
                "sigma": (np.asarray(sig) / unit).tolist()}

    def one(name, init):
        r = init.result
        if r is None:
            return None
        return {"frame": SCHEMES[name].frame(scenario.turntable.axes), "attitude_error_arcsec": enu(init.end_error), "sigma_arcsec": enu(r.sigma[:3]),
                "gyro_drift_dph": est(r.gyro_bias, drawn[0], r.sigma[5:8], units.DEG_PER_H),
                "accel_bias_ug": est(r.accel_bias, drawn[1], r.sigma[8:11], units.MICRO_G)}
    return {"duration_h": al["duration_h"], "coarse_s": al["coarse_s"], "velocity": al["velocity"],
            "compensate_increments": al["compensate_increments"], "schemes": {name: one(name, init) for name, init in inits.items()}}


def linear_max(linear):
    """Maximum absolute values of a linear prediction's columns, in FIELDS units."""
    return _block(np.abs(linear[:, 1:]).max(0))


def table(summaries, block="max_abs", labels=None):
    """A Markdown table of the schemes' errors: rows the FIELDS, columns scheme per summary."""
    labels = labels or [None] * len(summaries)
    head, cols = ["error"], []
    for s, lab in zip(summaries, labels):
        for name, res in s["schemes"].items():
            head.append(f"{name}" + (f" ({lab})" if lab else ""))
            cols.append(res[block])
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for key, label, unit, _ in FIELDS:
        cells = ["—" if c[key] is None else f"{c[key]:.4g}" for c in cols]
        lines.append(f"| {label} ({unit}) | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def markdown(scenario, models, summ, linear, figures):
    """report.md: the comparison table first, then the schemes, the linear model, the scenario, the
    error parameters and the values drawn for this run, and the figures. ``models`` are the run's
    pipeline.ErrorModels."""
    lin = {name: {"max_abs": linear_max(v)} for name, v in linear.items()}
    h = summ["hours"]
    off = f"; terms switched off: {', '.join(summ['off'])}" if summ.get("off") else ""
    parts = [f"# {scenario.name}: {h:g} h, seed {summ['seed']}{' (ideal sensors)' if summ['ideal'] else ''}{off}",
             "", "## Maximum absolute errors of the vehicle (the paper's Table 1)", "",
             table([summ]), "", *_stopped(summ), *_alignment(summ), "## The schemes", "",
             *(f"- **{name}**: {SCHEMES[name].description}." for name in summ["schemes"] if name in SCHEMES),
             "", "## Final errors", "", table([summ], "final"), "",
             "## The linear error model's prediction (maximum absolute values)", "",
             "Constant biases (less what a self-alignment compensated), gyro scale factors, the encoder's offset, "
             "harmonics, latency and sampling, the turntable's realized lag, the attitude error at the navigation's "
             "start; no noise (rotsins_mj.evaluation.linear).", "", table([{"schemes": lin}]), "",
             "## Scenario", "", f"{scenario.description}", "",
             f"Site {scenario.latitude / units.DEG:.4f} deg N, {scenario.longitude / units.DEG:.4f} deg E, "
             f"{scenario.height:g} m; IMU {scenario.imu_rate} Hz, physics {scenario.physics_rate} Hz; "
             + (f"the navigation starts from a {scenario.nav_start / 3600:g} h self-alignment (above)." if scenario.alignment
              else f"initial errors (E, N, U) {', '.join(f'{e / units.ARCSEC:.1f}' for e in scenario.initial_error)} arcsec."),
             "",
             "## Error parameters (as resolved, terms switched off zeroed)", "",
             *parameter_table(models.resolved), "",
             "## The errors drawn for this run (constant plus turn-on, per sensor axis)", "",
             *drawn_table(models.sensors), "", "## Figures", ""]
    parts += [f"![{name}]({name}.png)" for name in figures]
    parts += ["", f"Wall time {summ['wall_s']:.0f} s, {summ['speed_x_real_time']:.0f} x real time.", ""]
    return "\n".join(parts)


def _alignment(summ):
    """The self-alignment's section: per scheme, where it left the attitude and what it estimated."""
    a = summ.get("alignment")
    if a is None:
        return []
    trio = lambda v, f: ", ".join(format(x, f) for x in v)
    lines = ["## Self-alignment", "",
             f"{a['duration_h']:g} h before the navigation ({a['coarse_s']:g} s coarse, inertial-frame; then a Kalman "
             f"filter on the zero velocity of the {'swing table centre' if a['velocity'] == 'pivot' else 'IMU'}), "
             "each scheme aligning on its own increments in the frame it integrates, and starting from what it "
             f"found; the estimated drifts and biases (in the IMU's axes, turned into the scheme's frame by the "
             f"measured angle) {'compensated' if a['compensate_increments'] else 'not compensated'} in its navigation.", "",
             "| scheme (frame) | attitude error E, N, U (arcsec) | filter 1-sigma (arcsec) | gyro drift x, y, z "
             "estimated / drawn (deg/h) | accelerometer bias estimated / drawn (micro-g) |", "|---|---|---|---|---|"]
    for name, s in a["schemes"].items():
        if s is None:
            lines.append(f"| {name} | did not finish (its encoder failed) | | | |")
            continue
        e, sig, g, b = s["attitude_error_arcsec"], s["sigma_arcsec"], s["gyro_drift_dph"], s["accel_bias_ug"]
        lines.append(f"| {name} ({s['frame']}) | {trio(e.values(), '+.3f')} | {trio(sig.values(), '.3f')} | "
                     f"{trio(g['estimated'], '+.4f')} / {trio(g['drawn'], '+.4f')} | "
                     f"{trio(b['estimated'], '+.2f')} / {trio(b['drawn'], '+.2f')} |")
    return lines + [""]


def _stopped(summ):
    """A line under the comparison table when a scheme could not navigate to the end."""
    at = {k: s.get("stopped_at_s") for k, s in summ["schemes"].items()}
    if all(v is None for v in at.values()):
        return []
    went = [k for k, v in at.items() if v is None]
    return ["Navigation stopped (the encoder gave no reading): "
            + ", ".join(f"{k} at {v:g} s" for k, v in at.items() if v is not None)
            + (f"; {', '.join(went)} navigated to the end." if went else "."), ""]


def parameter_table(errors):
    """Markdown rows of a resolved [errors] table: one row per key, per-axis values inline, the
    unit and meaning from the key's own documentation (sensors.error_models.SCHEMA)."""
    rows = ["| key | value | meaning (unit) |", "| --- | --- | --- |"]
    for group, keys in SCHEMA.items():
        if not isinstance(keys, dict) or group not in errors:
            continue
        for key, spec in keys.items():
            rows.append(f"| {group}.{key} | {_value(errors[group][key])} | {getattr(spec, 'doc', '') or '—'} |")
    return rows


def _value(v):
    if isinstance(v, list) and v and isinstance(v[0], dict):
        return "; ".join(", ".join(f"{k} {x:g}" for k, x in item.items()) for item in v)
    if isinstance(v, list):
        return ", ".join(f"{x:g}" for x in v) if v else "none"
    return f"{v:g}" if isinstance(v, (int, float)) else str(v)


def drawn_table(sensors):
    """Markdown rows of the fixed biases drawn for the run (constant plus the turn-on draw), per
    axis of the IMU frame: gyro drifts in deg/h, accelerometer biases in micro-g."""
    g, a = sensors.gyro, sensors.accel
    rows = ["| sensor | x | y | z | of which the turn-on draw (x, y, z) |", "| --- | --- | --- | --- | --- |"]
    for label, t, unit in (("gyro drift (deg/h)", g, units.DEG_PER_H), ("accelerometer bias (micro-g)", a, units.MICRO_G)):
        total, turnon = t.bias_fixed / unit, (t.bias_fixed - t.spec.bias) / unit
        rows.append(f"| {label} | " + " | ".join(f"{x:+.4g}" for x in total) + " | "
                    + ", ".join(f"{x:+.4g}" for x in turnon) + " |")
    return rows


def axes_grid(n, title, width=9):
    """A figure of n panels stacked on one time axis (matplotlib without a display), laid out by
    matplotlib's constrained layout so that the figure's legend (legend) sits below the panels."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(n, 1, figsize=(width, 2.4 * n + 1.4), sharex=True, squeeze=False, layout="constrained")
    fig.suptitle(title)
    return fig, axes[:, 0]


def legend(fig, note=None):
    """The figure's one legend, below its panels and outside the data: every labelled curve of
    its panels once (the first of a label), ``note`` (a sentence on what the figure shows, or None)
    as its title."""
    handles = {}
    for ax in fig.axes:
        for h, label in zip(*ax.get_legend_handles_labels()):
            handles.setdefault(label, h)
    title = None if note is None else "\n".join(textwrap.wrap(note, 130))
    width = fig.get_figwidth() * fig.dpi
    for ncols in range(min(3, len(handles)), 0, -1):          # as many columns as fit the figure's width
        box = fig.legend(list(handles.values()), list(handles), loc="outside lower center", ncols=ncols,
                         fontsize=7, title=title, title_fontsize=7)
        if ncols == 1 or box.get_window_extent(fig.canvas.get_renderer()).width <= 0.98 * width:
            return box
        box.remove()


def envelope(x, y, bins=ENVELOPE_BINS):
    """The rows of a curve (x, y) that its line plot ``bins`` pixels wide shows: of each of
    ``bins`` runs of consecutive rows, the first, the lowest, the highest and the last, in order
    (the rows past the last whole run kept as they are); the curve itself if it has fewer than
    four rows a run. A 24 h series of 86 400 rows draws as 4000, the same picture in a fifth of
    the time."""
    m = len(y) // bins
    if m < 4:
        return x, y
    cut = m * bins
    runs = y[:cut].reshape(bins, m)
    picks = np.column_stack([np.zeros(bins, int), runs.argmin(1), runs.argmax(1), np.full(bins, m - 1)])
    idx = np.concatenate([(np.sort(picks, axis=1) + m * np.arange(bins)[:, None]).ravel(), np.arange(cut, len(y))])
    return x[idx], y[idx]


def coincidence(a, b, columns):
    """How far apart curves ``a`` and ``b`` ((M, 1 + k) rows: t, then columns) are drawn: their
    largest difference in each of ``columns`` as a fraction of that panel's span (the larger of
    the two curves' ranges), the worst panel's; 0 for identical curves, inf where their times or
    gaps (NaN) differ or one is flat where the other is not."""
    if a.shape != b.shape or not np.array_equal(a[:, 0], b[:, 0]):
        return np.inf
    worst = 0.0
    for j in columns:
        ya, yb = a[:, 1 + j], b[:, 1 + j]
        if not np.array_equal(np.isnan(ya), np.isnan(yb)):
            return np.inf
        ok = ~np.isnan(ya)
        if not ok.any():
            continue
        d, span = np.abs(ya[ok] - yb[ok]).max(), max(np.ptp(ya[ok]), np.ptp(yb[ok]))
        worst = max(worst, 0.0 if d == 0 else d / span if span > 0 else np.inf)
    return worst


def _styled(curves, columns):
    """[(label, rows, style)] of ``curves`` [(name, rows, colour, dashed: a linear prediction)]: a
    curve that coincides with a later one of its kind (coincidence within COINCIDE, less than a
    pixel of the panel) is drawn wider and paler beneath it, so that both show, and its label says
    which it equals and how closely."""
    out, depth = [], {}
    for i in reversed(range(len(curves))):
        name, rows, colour, dashed = curves[i]
        label = f"{name}, linear model" if dashed else name
        later = [(coincidence(rows, curves[k][1], columns), k) for k in range(i + 1, len(curves))
                 if curves[k][3] == dashed]
        gap, k = min(later, default=(np.inf, None))
        style = {"color": colour, "ls": "--" if dashed else "-", "lw": 1.0 if dashed else 0.9}
        if gap <= COINCIDE:
            depth[i] = depth.get(k, 0) + 1
            style.update(lw=style["lw"] + 2.4 * depth[i], alpha=0.4, zorder=1.5)
            other = curves[k][0] + ("'s" if dashed else "")
            label += f" (= {other}" + (")" if gap == 0 else f", within {100 * gap:.1g} % of the span)")
        out.append((label, rows, style))
    return out[::-1]


def error_plot(title, series, linear, columns, note=None):
    """Errors against time in hours, one panel per column (index into PLOT_FIELDS), every curve
    solid and its linear prediction dashed, one legend below the panels (``note`` its title);
    ``series`` and ``linear`` (or None) map a curve's name (a scheme's gets its colour) to
    (M, 12) rows. Curves that coincide are drawn so that both show (_styled). Returns the Figure."""
    colour = {name: SCHEMES[name].colour if name in SCHEMES else f"C{k}" for k, name in enumerate(series)}
    curves = [(name, s, colour[name], False) for name, s in series.items()]
    curves += [(name, li, colour[name], True) for name, li in (linear or {}).items() if name in series]
    styled = _styled(curves, columns)
    fig, axes = axes_grid(len(columns), title)
    for ax, j in zip(axes, columns):
        _, label, unit, scale = PLOT_FIELDS[j]
        for name, rows, style in styled:
            ax.plot(*envelope(rows[:, 0] / units.HOUR, rows[:, 1 + j] / scale), label=name, **style)
        ax.set_ylabel(f"{label} error ({unit})")
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time (h)")
    legend(fig, note)
    return fig


def error_figure(path, title, series, linear, columns, note=None):
    """error_plot written to ``path`` (save)."""
    return save(error_plot(title, series, linear, columns, note), path)


def check(fig):
    """Each panel's (x label, y label, the figure's legend entries), or ValueError: every figure
    a person reads has a title, a y label in 'name (unit)' form on every panel, a time axis with
    its unit, and one legend, the figure's, outside the data."""
    where = fig.get_suptitle()
    if not where:
        raise ValueError("a figure has no title")
    if len(fig.legends) != 1 or any(ax.get_legend() for ax in fig.axes):
        raise ValueError(f"{where}: {len(fig.legends)} figure legends and {sum(bool(ax.get_legend()) for ax in fig.axes)} "
                         "panel legends; one figure legend wanted")
    entries = [t.get_text() for t in fig.legends[0].get_texts()]
    panels = [(ax.get_xlabel(), ax.get_ylabel(), entries) for ax in fig.axes]
    for p in panels:
        if not ("(" in p[1] and p[1].endswith(")")) or not entries:
            raise ValueError(f"{where}: a panel lacks a y label with units or the figure a legend: {p}")
    if not fig.axes[-1].get_xlabel().endswith(")"):
        raise ValueError(f"{where}: the x axis has no label with units")
    return panels


def save(fig, path):
    """Write a figure as PNG and close it; return check's panels (refusing a figure that fails it)."""
    import matplotlib.pyplot as plt
    try:
        panels = check(fig)
        write_atomic(path, lambda tmp: fig.savefig(tmp, dpi=110), keep_suffix=True)
    finally:
        plt.close(fig)
    return panels


def _zoom_start(t, turntable):
    """Where the motion figure's short window starts: 20 s before the turntable first moves by a
    degree (the window shows the swing and a turn), or at the start; the window kept inside t."""
    moved = np.flatnonzero(np.any(np.abs(turntable - turntable[:1]) > units.DEG, axis=1))
    t0 = t[0] if not len(moved) else max(t[0], np.floor(t[moved[0]] - 20.0))
    return min(t0, max(t[0], t[-1] - MOTION_ZOOM_S))


def _band(t, y, seconds):
    """The envelope of y(t) per run of ``seconds`` (at most 1/50 of the record): (run centres,
    lows, highs)."""
    m = max(1, min(int(round(seconds / (t[1] - t[0]))) if len(t) > 1 else 1, len(t) // 50))
    cut = len(t) // m * m
    runs = y[:cut].reshape(-1, m)
    return t[:cut].reshape(-1, m).mean(1), runs.min(1), runs.max(1)


def motion_plot(title, motion, names):
    """The truth's swing angles and the turntable angles (of the axes ``names``): a short window
    (MOTION_ZOOM_S) at the left, where the swing's periods show, beside the whole motion window at
    the right, the swing as its envelope (lowest to highest per MOTION_BAND_S). Returns the Figure."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(2, 2, figsize=(11, 6.6), sharex="col", layout="constrained", width_ratios=(1, 2))
    fig.suptitle(title)
    t, tt = motion[:, 0], np.unwrap(motion[:, 4:], axis=0) / units.DEG
    t0 = _zoom_start(t, motion[:, 4:])
    near = (t >= t0) & (t <= t0 + MOTION_ZOOM_S)
    heading = np.angle(np.exp(1j * (motion[:, 3] - motion[0, 3])))
    for y, label, colour in ((motion[:, 1], "roll", "C0"), (motion[:, 2], "pitch", "C1"),
                             (heading, "heading change", "C2")):
        axes[0, 0].plot(t[near], y[near] / units.DEG, color=colour, lw=0.9, label=label)
        tb, lo, hi = _band(t, y / units.DEG, MOTION_BAND_S)
        axes[0, 1].fill_between(tb / 60, lo, hi, step="mid", color=colour, alpha=0.25, lw=0.8, edgecolor=colour,
                                label=f"{label}: lowest to highest per {MOTION_BAND_S:g} s")
    for j, colour in zip(range(tt.shape[1]), ("tab:purple", "tab:brown", "tab:olive")):
        label = "turntable angle" if tt.shape[1] == 1 else f"turntable angle {names[j]}"
        axes[1, 0].plot(t[near], tt[near, j], color=colour, lw=1.0, label=label)
        axes[1, 1].plot(t / 60, tt[:, j], color=colour, lw=1.0, label=label)
    for ax in axes[:, 1]:
        ax.axvspan(t0 / 60, min(t0 + MOTION_ZOOM_S, t[-1]) / 60, color="0.85", zorder=0, label="the window at the left")
    axes[0, 0].set_title(f"{MOTION_ZOOM_S:g} s from t = {t0:g} s", fontsize=9)
    axes[0, 1].set_title(f"the first {t[-1] / 60:.3g} min", fontsize=9)
    for ax, label in zip(axes.ravel(), ("swing table (deg)", "swing table, envelope (deg)",
                                        "turntable angle (deg)", "turntable angle (deg)")):
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    axes[1, 0].set_xlabel("time (s)")
    axes[1, 1].set_xlabel("time (min)")
    legend(fig)
    return fig


def figures(out, scenario, series, linear, motion, alignment=None):
    """Write the run's PNG figures into ``out``; return {name (without .png): its panels (see
    check)}, in report order. The vehicle's attitude error (attitude.png) holds the shock
    absorber's deflection, which no scheme sees and the linear model does not predict (tens of
    arcsec under the swing): the linear model is drawn on frame.png, the navigation's own
    attitude error, where the Schuler oscillations show. ``alignment`` ({scheme: its Aligned
    initialiser}, the biases its increments hold) adds alignment.png first."""
    name = scenario.name
    aligned = alignment is not None and any(len(init.rows()) for init in alignment[0].values())
    first = {"alignment": save(alignment_plot(scenario, *alignment), out / "alignment.png")} if aligned else {}
    return {**first,
            "attitude": error_figure(out / "attitude.png", f"{name}: vehicle attitude errors", series, None, (1, 0, 2),
                                     note=ATTITUDE_NOTE),
            "frame": error_figure(out / "frame.png", f"{name}: attitude errors of the frame each scheme integrates",
                                  series, linear, (8, 9, 10)),
            "velocity": error_figure(out / "velocity.png", f"{name}: vehicle velocity errors", series, linear, (3, 4)),
            "position": error_figure(out / "position.png", f"{name}: vehicle position errors", series, linear, (5, 6, 7)),
            "motion": save(motion_plot(f"{name}: truth motion", motion, scenario.turntable.axes), out / "motion.png")}


def weakly_observable(sigma_first, sigma_last):
    """Which of the fine alignment's bias estimates the schedule leaves weakly observable, from the
    filter's 1-sigma of the gyro drifts x, y, z and accelerometer biases x, y, z (6,) at its first
    update and its last: a (2, 3) bool array (gyro, then accelerometer), True where the last is
    still above WEAK of the first (the filter learned little of that state from the velocity)."""
    return (np.asarray(sigma_last) > WEAK * np.asarray(sigma_first)).reshape(2, 3)


def alignment_plot(scenario, inits, drawn):
    """Each scheme's self-alignment ({name: its Aligned initialiser}, on its own increments): the
    attitude error (E, N, U) of its frame against time, with the filter's 3-sigma (the band: the
    reference scheme's, the first integrating the IMU frame; dotted: the others'), and the
    reference scheme's gyro drift and accelerometer bias estimates against the drawn values
    ``drawn`` (as alignment_summary's), the estimates the schedule leaves weakly observable
    (weakly_observable) in grey, named in the legend's title. Returns the Figure."""
    rows = {name: init.rows() for name, init in inits.items() if len(init.rows())}
    tt = scenario.turntable.axes
    ref = next((n for n in rows if SCHEMES[n].frame_of_imu(np.zeros((1, len(tt))), tt) is None), next(iter(rows)))
    fig, axes = axes_grid(5, f"{scenario.name}: self-alignment ({scenario.alignment['velocity']} velocity measured)")
    late = {name: r[len(r) // 10:] for name, r in rows.items()}   # what the y limits show (below)
    styled = dict(zip(rows, _styled([(name, r, SCHEMES[name].colour, False) for name, r in late.items()], range(3))))
    for ax, j, label in zip(axes[:3], range(3), ("east tilt", "north tilt", "heading")):
        top = 1e-3
        for name, r in rows.items():
            t, sig = r[:, 0] / units.HOUR, 3.0 * r[:, 10 + j] / units.ARCSEC
            colour = SCHEMES[name].colour
            text, _, style = styled[name]
            ax.plot(t, r[:, 1 + j] / units.ARCSEC, label=text.replace(name, f"{name} error", 1), **style)
            if name == ref:
                ax.fill_between(t, -sig, sig, color="0.85", label=f"{name} filter 3-sigma")
            else:
                ax.plot(t, sig, color=colour, ls=":", lw=0.6, label=f"{name} filter 3-sigma")
                ax.plot(t, -sig, color=colour, ls=":", lw=0.6)
            late = slice(len(t) // 10, None)                 # the coarse start's sigma would flatten the rest
            top = max(top, np.abs(r[late, 1 + j]).max() / units.ARCSEC, sig[late].max())
        ax.set_ylabel(f"{label}\n(arcsec)")
        ax.set_ylim(-1.5 * top, 1.5 * top)
    r, t = rows[ref], rows[ref][:, 0] / units.HOUR
    weak = weakly_observable(r[0, 15:21], r[-1, 15:21])      # STATES' 1-sigma from column 10
    for ax, cols, drawn, unit, label, w in (
            (axes[3], slice(4, 7), drawn[0], units.DEG_PER_H, "gyro drift\n(deg/h)", weak[0]),
            (axes[4], slice(7, 10), drawn[1], units.MICRO_G, "accel bias\n(micro-g)", weak[1])):
        for k, c in enumerate("xyz"):
            grey = {"color": "0.6" if w[k] else AXIS_COLOURS[k]}
            ax.plot(t, r[:, cols][:, k] / unit, lw=0.8, label=f"{c} estimated ({ref})" + (", weakly observable" if w[k] else ""), **grey)
            ax.axhline(drawn[k] / unit, ls="--", lw=0.8, label=f"{c} drawn" + (", weakly observable" if w[k] else ""), **grey)
        ax.set_ylabel(label)
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time (h)")
    legend(fig, _observability_note(scenario, weak))
    return fig


def _observability_note(scenario, weak):
    """The alignment figure's legend title: which estimates are grey and why, or None."""
    names = [f"{sensor} {c}" for sensor, w in zip(("gyro drift", "accelerometer bias"), weak)
             for c, flag in zip("xyz", w) if flag]
    if not names:
        return None
    axes = scenario.turntable.axes
    why = (" A single-axis turn about the vertical never turns the z sensors out of the vertical, so their "
           "errors are not modulated: the level velocity the filter measures sees a vertical accelerometer bias "
           "only through the small tilts, and a vertical drift only through the slow heading it builds."
           if tuple(axes) == ("z",) else "")
    return (f"Grey: {', '.join(names)}, weakly observable under this schedule (the filter's 1-sigma at the "
            f"end still above {100 * WEAK:g} % of its first).{why}")
