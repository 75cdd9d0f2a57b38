"""A run's summary (JSON), report (Markdown) and figures (PNG), in engineering units.

The quantities are the vehicle's errors of evaluation.track.TRACK_COLUMNS; each is reported in the unit
of the paper's Table 1 and figures (attitude in arcsec, heading in arcmin, velocity in m/s,
position in metres and the horizontal error in nautical miles), converted here with units.
"""

import numpy as np

from .. import units
from ..io.atomic import write_atomic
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


def _block(values):
    return {k: (None if v != v else float(v) / s) for (k, _, _, s), v in zip(FIELDS, values)}


def summary(scenario, seed, ideal, tracks, wall_s, off=(), stopped=None, linear=None, alignment=None):
    """The run's summary.json content; NaN (a result unavailable at the end) becomes null.

    ``max_abs`` and ``final`` are the vehicle's errors: its attitude error holds the mount's
    deflection, which no scheme sees. ``integrated_frame_max_arcsec`` is the maximum attitude
    error of the frame the scheme integrates (improved: the IMU; the conventional ones:
    s Rz(-alpha_m), the IMU turned back by the measured angle), the navigation proper.
    ``stopped_at_s`` is when a scheme could not navigate on (an encoder that failed), or None.
    ``linear_max_abs`` is the linear model's prediction of ``max_abs`` ({scheme: Track rows} in
    ``linear``), from the run's constant errors, from the navigation's start; None where not given.
    ``alignment`` ({scheme: its Aligned initialiser}, the run's SensorErrors) adds the
    self-alignment's outcome (alignment_summary). ``hours`` is the navigation's time, after the alignment."""
    out = {"scenario": scenario.name, "hours": (scenario.duration - scenario.nav_start) / units.HOUR, "seed": seed,
           "ideal": ideal,
            "off": sorted(off),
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


def alignment_summary(scenario, inits, sensors):
    """The self-alignment's outcome per scheme ({name: its Aligned initialiser}), each aligned on
    its own increments: the attitude error of the frame it integrates at the end (arcsec, E, N, U
    in n; where it starts), the filter's 1-sigma there, and the estimated gyro drifts (deg/h) and
    accelerometer biases (micro-g) against the drawn ones, in the IMU's axes (s); None for a
    scheme whose alignment never finished."""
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
                "gyro_drift_dph": est(r.gyro_bias, sensors.gyro.bias_fixed, r.sigma[5:8], units.DEG_PER_H),
                "accel_bias_ug": est(r.accel_bias, sensors.accel.bias_fixed, r.sigma[8:11], units.MICRO_G)}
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
             "Constant biases (less what a self-alignment fed back), gyro scale factors, the encoder's offset, "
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
    """A figure of n panels stacked on one time axis (matplotlib without a display)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(n, 1, figsize=(width, 2.4 * n + 0.6), sharex=True, squeeze=False)
    fig.suptitle(title)
    return fig, axes[:, 0]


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


def error_figure(path, title, series, linear, columns):
    """Errors against time in hours, one panel per column (index into PLOT_FIELDS), every curve
    solid and its linear prediction dashed; ``series`` and ``linear`` (or None) map a curve's
    name (a scheme's gets its colour) to (M, 12) rows."""
    fig, axes = axes_grid(len(columns), title)
    for ax, j in zip(axes, columns):
        _, label, unit, scale = PLOT_FIELDS[j]
        for k, (name, s) in enumerate(series.items()):
            style = {"color": SCHEMES[name].colour if name in SCHEMES else f"C{k}"}
            ax.plot(*envelope(s[:, 0] / units.HOUR, s[:, 1 + j] / scale), lw=0.8, label=name, **style)
            if linear and name in linear:
                li = linear[name]
                ax.plot(*envelope(li[:, 0] / units.HOUR, li[:, 1 + j] / scale), "--", lw=1.0,
                        label=f"{name}, linear model", **style)
        ax.set_ylabel(f"{label} error ({unit})")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="best")
    axes[-1].set_xlabel("time (h)")
    return save(fig, path)


def save(fig, path):
    """Write a figure as PNG and close it; return each panel's (x label, y label, legend entries).
    A panel without a y label in 'name (unit)' form or without a legend is an error: every
    figure a person reads carries its units and names its curves."""
    import matplotlib.pyplot as plt
    panels = []
    for ax in fig.axes:
        legend = ax.get_legend()
        panels.append((ax.get_xlabel(), ax.get_ylabel(), [t.get_text() for t in legend.get_texts()] if legend else []))
        if not ("(" in panels[-1][1] and panels[-1][1].endswith(")")) or not panels[-1][2]:
            raise ValueError(f"{path}: a panel lacks a y label with units or a legend: {panels[-1]}")
    if not fig.axes[-1].get_xlabel().endswith(")"):
        raise ValueError(f"{path}: the x axis has no label with units")
    fig.tight_layout()
    write_atomic(path, lambda tmp: fig.savefig(tmp, dpi=110), keep_suffix=True)
    plt.close(fig)
    return panels


def motion_figure(path, motion, names):
    """The truth's swing angles and the turntable angles (of the axes ``names``) over the motion window."""
    fig, axes = axes_grid(2, "Truth motion")
    t = motion[:, 0]
    hd = np.angle(np.exp(1j * (motion[:, 3] - motion[0, 3])))
    for y, lab in ((motion[:, 1], "roll"), (motion[:, 2], "pitch"), (hd, "heading change")):
        axes[0].plot(t, y / units.DEG, lw=0.8, label=lab)
    axes[0].set_ylabel("swing table (deg)")
    k = motion.shape[1] - 4
    for j, colour in zip(range(k), ("tab:green", "tab:purple", "tab:brown")):
        axes[1].plot(t, np.unwrap(motion[:, 4 + j]) / units.DEG, color=colour, lw=1.0,
                     label="turntable angle" if k == 1 else f"turntable angle {names[j]}")
    axes[1].set_ylabel("turntable angle (deg)")
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="upper right")
    axes[-1].set_xlabel("time (s)")
    return save(fig, path)


def figures(out, scenario, series, linear, motion, alignment=None):
    """Write the run's PNG figures into ``out``; return {name (without .png): its panels (see
    save)}, in report order. The vehicle's attitude error (attitude.png) holds the shock
    absorber's deflection, which no scheme sees (tens of arcsec under the swing); frame.png is the
    navigation's own attitude error, where the Schuler oscillations and the linear model show.
    ``alignment`` ({scheme: its Aligned initialiser}, the run's SensorErrors) adds alignment.png first."""
    title = f"{scenario.name}: vehicle"
    aligned = alignment is not None and any(len(init.rows()) for init in alignment[0].values())
    first = {"alignment": alignment_figure(out / "alignment.png", scenario, *alignment)} if aligned else {}
    return {**first, "attitude": error_figure(out / "attitude.png", f"{title} attitude errors (the mount's deflection included)",
                                     series, linear, (1, 0, 2)),
            "frame": error_figure(out / "frame.png", f"{scenario.name}: attitude errors of the frame each scheme "
                                  "integrates", series, linear, (8, 9, 10)),
            "velocity": error_figure(out / "velocity.png", f"{title} velocity errors", series, linear, (3, 4)),
            "position": error_figure(out / "position.png", f"{title} position errors", series, linear, (5, 6, 7)),
            "motion": motion_figure(out / "motion.png", motion, scenario.turntable.axes)}


def alignment_figure(path, scenario, inits, sensors):
    """Each scheme's self-alignment ({name: its Aligned initialiser}, on its own increments): the
    attitude error (E, N, U) of its frame against time, with the filter's 3-sigma (the band: the
    reference scheme's, the first integrating the IMU frame; dotted: the others'), and the
    reference scheme's gyro drift and accelerometer bias estimates against the drawn values."""
    rows = {name: init.rows() for name, init in inits.items() if len(init.rows())}
    tt = scenario.turntable.axes
    ref = next((n for n in rows if SCHEMES[n].frame_of_imu(np.zeros((1, len(tt))), tt) is None), next(iter(rows)))
    fig, axes = axes_grid(5, f"{scenario.name}: self-alignment ({scenario.alignment['velocity']} velocity measured)")
    for ax, j, label in zip(axes[:3], range(3), ("east tilt", "north tilt", "heading")):
        top = 1e-3
        for name, r in rows.items():
            t, sig = r[:, 0] / units.HOUR, 3.0 * r[:, 10 + j] / units.ARCSEC
            colour = SCHEMES[name].colour
            ax.plot(t, r[:, 1 + j] / units.ARCSEC, color=colour, lw=0.8, label=f"{name} error")
            if name == ref:
                ax.fill_between(t, -sig, sig, color="0.85", label=f"{name} filter 3-sigma")
            else:
                ax.plot(t, sig, color=colour, ls=":", lw=0.6)
                ax.plot(t, -sig, color=colour, ls=":", lw=0.6)
            late = slice(len(t) // 10, None)                 # the coarse start's sigma would flatten the rest
            top = max(top, np.abs(r[late, 1 + j]).max() / units.ARCSEC, sig[late].max())
        ax.set_ylabel(f"{label}\n(arcsec)")
        ax.set_ylim(-1.5 * top, 1.5 * top)
    r, t = rows[ref], rows[ref][:, 0] / units.HOUR
    for ax, cols, drawn, unit, label in ((axes[3], slice(4, 7), sensors.gyro.bias_fixed, units.DEG_PER_H, "gyro drift\n(deg/h)"),
                                         (axes[4], slice(7, 10), sensors.accel.bias_fixed, units.MICRO_G, "accel bias\n(micro-g)")):
        for k, c in enumerate("xyz"):
            line, = ax.plot(t, r[:, cols][:, k] / unit, lw=0.8, label=f"{c} estimated ({ref})")
            ax.axhline(drawn[k] / unit, color=line.get_color(), ls="--", lw=0.8, label=f"{c} drawn")
        ax.set_ylabel(label)
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7, loc="upper right")
    axes[-1].set_xlabel("time (h)")
    return save(fig, path)
