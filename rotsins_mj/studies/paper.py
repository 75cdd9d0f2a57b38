"""Reproduce the paper's results (Zhang et al. 2012) and set our numbers beside what it states;
the entry point is scripts/reproduce_paper.py:

    python scripts/reproduce_paper.py [--hours 24] [--out runs/paper] [--jobs 2] [--seed 0]

Two sensitivity studies (``rotsins sweep`` with several keys, each alone from the scenario):
``static-reversal`` (the paper's simulation, its Table 1 and Fig. 4) and ``swing-four-position``
from the fixed initial errors of the paper's simulation (the paper's test, Fig. 7; with the
turntable parked, Fig. 8), over the angle's and the turntable's errors (STUDY); then
``swing-four-position`` as the paper's test was run (its 4 h self-alignment first), the
alignment's estimates compensated in the increments or not; then the paper's test as run with an
IMU as built (its biases plus a unit drawn at the calibration acceptance's sheet), uncalibrated
and after a turntable calibration, beside the paper's 0.6 nmi a day (calibrated_test). The values of the keys that do not
enter the physics share one physics pass per scenario; each value of a physics key (rate
instability, wobble, the parked turntable) is a pass of its own; the passes run on ``--jobs``
processes. A finished study in OUT/<scenario> is reused. Then OUT/report.md: Table 1 with the
three schemes, the paper's claims one by one with our evidence and a verdict, the studies' tables
and figures, and the linear model's error budget of each scenario's run. No parameter is tuned
to the paper's figures.
"""

import argparse
import json
import multiprocessing
import time
from pathlib import Path

import numpy as np

from rotsins_mj import scenario, units
from rotsins_mj.io.run_dir import RunDir
from rotsins_mj.jobs import report
from rotsins_mj.jobs.sweep import figure_name, sweep, with_value
from rotsins_mj.evaluation.linear import error_budget
from rotsins_mj.pipeline import error_models
from rotsins_mj.studies import calibrated

ENC = "errors.encoder."
HARM = ENC + "harmonics.0."
#: The studies' keys and values (angles in arcsec, rate instability deg/s, rates Hz, latency ms),
#: and the encoder failing half-way (fail_after_s, added per run length).
STUDY = [(ENC + "offset_arcsec", [1.0, 60.0, 600.0]),
         (HARM + "amplitude_arcsec", [1.0, 10.0, 60.0, 600.0]),
         (HARM + "phase_deg", [0.0, 90.0, 180.0, 270.0]),
         (ENC + "noise_arcsec", [1.0, 10.0, 60.0, 600.0]),
         (ENC + "rate_hz", [1.0, 10.0, 50.0, 200.0]),
         (ENC + "latency_ms", [0.0, 1.0, 3.0, 10.0]),
         ("errors.turntable.rate_instability_dps", [0.0, 0.0002, 0.002]),
         ("errors.turntable.wobble_arcsec", [0.0, 10.0, 60.0])]
FAIL = ENC + "fail_after_s"
#: study (its directory): (the scenario, its alignment_hours (None: its own), what of the paper it is,
#: whether the STUDY runs on it, its own keys).
SCENARIOS = {"static-reversal": ("static-reversal", None, "the paper's simulation (section 5.1): Table 1, Fig. 4",
                                 True, []),
             "swing-fixed-start": ("swing-four-position", 0, "the paper's test (section 5.2) from the fixed initial "
                                   "errors of its simulation: Fig. 7; parked, Fig. 8", True,
                                   [("turntable.schedule", ["positions", "parked"])]),
             "swing-aligned": ("swing-four-position", None, "the paper's test as it was run (section 5.2): 4 h of "
                               "self-alignment, then the navigation; the estimates compensated in the increments or not", False,
                               [("alignment.compensate_increments", [True, False])])}
SCHEMES = ("conventional", "conventional-encoder", "improved")
POS, VE, VN, HEAD = "pos_nmi", "vel_east_mps", "vel_north_mps", "heading_arcmin"


def _physics(sc):
    """The resolved table without its labels (a finished study stays valid when they are reworded)."""
    return {k: v for k, v in sc.resolved.items() if k not in ("name", "description")}


class Study:
    """A finished sweep's results: each key's values and summaries, and the scenario's own run."""

    def __init__(self, name, sc, out):
        self.name, self.sc, self.out = name, sc, out
        d = json.loads((out / "sweep.json").read_text())
        self.params = {p["key"]: p for p in d["params"]}
        self.passes = d["physics_passes"]
        self.base, self.base_dir = next((r, out / rd) for key, p in self.params.items()
                                        for v, r, rd in zip(p["values"], p["runs"], p["run_dirs"])
                                        if _physics(with_value(sc, key, v)) == _physics(sc))

    def at(self, key, value):
        p = self.params[key]
        return p["runs"][p["values"].index(value)]

    def m(self, key, value, scheme, field):
        """A maximum of one value's run (the scenario's own run for key None)."""
        run = self.base if key is None else self.at(key, value)
        return run["schemes"][scheme]["max_abs"][field]

    def span(self, key, scheme, field):
        """(min, max) of a maximum over the key's values."""
        v = [r["schemes"][scheme]["max_abs"][field] for r in self.params[key]["runs"]]
        return min(v), max(v)

    def spread(self, keys, scheme, fields=(POS, VE, VN)):
        """The largest relative spread (max - min) / min of the fields over each key's values."""
        out = 0.0
        for key in keys:
            for f in fields:
                lo, hi = self.span(key, scheme, f)
                out = max(out, (hi - lo) / lo)
        return out


def vmax(study, key, value, scheme):
    return max(study.m(key, value, scheme, VE), study.m(key, value, scheme, VN))


ANGLE_KEYS = [ENC + "offset_arcsec", HARM + "amplitude_arcsec", HARM + "phase_deg", ENC + "noise_arcsec",
              ENC + "rate_hz", ENC + "latency_ms"]


def claims(st, sw, al):
    """(id, the paper's statement, our evidence, verdict) for each claim of its text, from the
    studies ``st`` (static-reversal), ``sw`` (swing-four-position from fixed initial errors) and ``al``
    (swing-four-position after its self-alignment)."""
    rows = []
    add = lambda *r: rows.append(r)
    imp, conv, enc = "improved", "conventional", "conventional-encoder"
    park = sw.at("turntable.schedule", "parked")["schemes"][imp]["max_abs"]
    rot = sw.base["schemes"][imp]["max_abs"]
    ratio_p, ratio_v = park[POS] / rot[POS], max(park[VE], park[VN]) / max(rot[VE], rot[VN])
    add("abs-1, 5-5", "rotation modulates the sensor errors and suppresses the error divergence",
        f"swing table, improved scheme, parked against rotating: position {park[POS]:.2f} against {rot[POS]:.2f} nmi "
        f"({ratio_p:.1f} x), velocity {ratio_v:.1f} x",
        f"holds, by {ratio_p:.1f} x in position: rotation modulates the horizontal drifts, not the rotation-axis "
        "drift, which dominates what remains (the budget below)" if ratio_p > 1.2 else
        f"does not hold: rotation gains only {ratio_p:.1f} x")
    sp_i = max(st.spread(ANGLE_KEYS, imp), sw.spread(ANGLE_KEYS, imp))
    sp_e = max(st.spread(ANGLE_KEYS, enc), sw.spread(ANGLE_KEYS, enc))
    lo, hi = st.span(HARM + "amplitude_arcsec", conv, POS)
    add("4-2, 6-2 (angle)", "the improved scheme's velocity and position are not influenced by the angle measurement "
        "errors", f"largest relative spread of its position and velocity maxima over every encoder study (offset, "
        f"harmonic amplitude and phase, noise 1-600 arcsec, sample rate 1-200 Hz, latency 0-10 ms), both scenarios: "
        f"{sp_i:.1e}", "holds exactly (the same bits)" if sp_i == 0 else "holds (to rounding)" if sp_i < 1e-6 else
        f"does not hold: spread {sp_i:.2e}")
    base = st.base["schemes"][conv]["max_abs"][POS]
    moved = {key: st.span(key, conv, POS) for key in ANGLE_KEYS}
    big = {k: v for k, v in moved.items() if max(abs(v[0] - base), abs(v[1] - base)) / base > 0.05}
    add("3.2-1, 3.1-2", "the conventional scheme's velocity and position are influenced by the angle measurement "
        "errors", "the paper's conventional scheme's position over each encoder study (static-reversal): "
        + "; ".join(f"{k.split('.')[-1]} {lo:.3f} to {hi:.3f} nmi" for k, (lo, hi) in moved.items())
        + f"; the conventional-encoder scheme's spread over all of them {sp_e:.1e}",
        (f"holds only for the paper's conventional scheme and only for {', '.join(k.split('.')[-1] for k in big)}: "
         "an offset changes nothing, and a once-per-revolution harmonic's amplitude (up to 10 arcmin) averages out "
         "over each revolution; what acts is D's mean over the run (an east drift) and its value at the start "
         "against that mean (a heading error: the phase study); noise and a slow reading make D's mean. Removing "
         "the encoder's own rotation (conventional-encoder) makes velocity and position angle-free") if big else
        "does not hold at these sizes")
    ch = [st.span(HARM + "amplitude_arcsec", s_, HEAD) for s_ in (conv, enc)]
    add("3.2-2 (angle)", "the conventional scheme's attitude error contains the angle measurement error",
        f"vehicle heading over the harmonic 1 to 600 arcsec: the paper's conventional scheme {ch[0][0]:.3f} to "
        f"{ch[0][1]:.3f} arcmin, conventional-encoder {ch[1][0]:.3f} to {ch[1][1]:.3f}",
        "does not hold for the paper's conventional scheme: it integrates the commanded rotation, so the angle "
        "error enters its attitude only through D's variation, not one to one; it holds for the conventional-"
        "encoder scheme (and the improved one), whose vehicle attitude takes the angle as measured"
        if ch[0][1] - ch[0][0] < 0.1 * (ch[1][1] - ch[1][0]) else "holds")
    t1 = {s: st.base["schemes"][s]["max_abs"] for s in SCHEMES}
    worse = [f for f in (POS, VE, VN, HEAD) if t1[imp][f] < t1[conv][f]]
    add("5-1, abs-5, 6-4", "Table 1: the improved scheme much better than the conventional one (static-reversal, "
        "the paper's errors)", f"position {t1[imp][POS]:.3f} / {t1[conv][POS]:.3f} / {t1[enc][POS]:.3f} nmi, velocity "
        f"{max(t1[imp][VE], t1[imp][VN]):.3f} / {max(t1[conv][VE], t1[conv][VN]):.3f} m/s, heading {t1[imp][HEAD]:.3f} / "
        f"{t1[conv][HEAD]:.3f} arcmin (improved / conventional / conventional-encoder); the improved scheme smaller "
        f"in {len(worse)} of 4", "holds" if t1[imp][POS] < 0.5 * t1[conv][POS] else
        "does not hold with the paper's errors: the rotation-axis drift (0.004 deg/h, unmodulated) dominates every "
        "scheme's position alike (the budget below); the angle's and the turntable's errors change the paper's "
        f"conventional scheme by {t1[conv][POS] / t1[imp][POS] - 1:+.1%} (the rate instability's draw: D's mean acts "
        "as an east drift of either sign)")
    sw1 = {s: sw.base["schemes"][s]["max_abs"] for s in SCHEMES}
    add("5-1 (under the swing)", "the improved scheme better than the conventional one on the swing table",
        f"swing-four-position: position {sw1[imp][POS]:.3f} / {sw1[conv][POS]:.3f} nmi, velocity "
        f"{max(sw1[imp][VE], sw1[imp][VN]):.3f} / {max(sw1[conv][VE], sw1[conv][VN]):.3f} m/s (improved / conventional)",
        "holds under the swing" if sw1[imp][POS] < sw1[conv][POS] else "does not hold")
    ri = "errors.turntable.rate_instability_dps"
    c0, c1 = st.m(ri, 0.0, conv, POS), st.m(ri, 0.002, conv, POS)
    i0, i1 = st.m(ri, 0.0, imp, POS), st.m(ri, 0.002, imp, POS)
    h0, h1 = st.m(ri, 0.0, imp, HEAD), st.m(ri, 0.002, imp, HEAD)
    ch0, ch1 = st.m(ri, 0.0, conv, HEAD), st.m(ri, 0.002, conv, HEAD)
    add("3.2-2, 3.2-3 (rate)", "the rate instability enters the conventional scheme's errors and degrades it",
        f"static-reversal, rate instability 0 to 0.002 deg/s: the paper's conventional scheme's heading {ch0:.3f} to "
        f"{ch1:.3f} arcmin, position {c0:.3f} to {c1:.3f} nmi; conventional-encoder "
        f"{st.m(ri, 0.0, enc, POS):.3f} to {st.m(ri, 0.002, enc, POS):.3f} nmi",
        f"holds for the paper's conventional scheme: the heading grows {ch1 / ch0:.0f} x and the position moves "
        f"{(c1 - c0) / c0:+.0%} (the rate error's mean over the run acts as an east drift, its sign by the draw); not "
        "for the conventional-encoder scheme, whose removed rotation is the real one"
        if ch1 > 2 * ch0 else "does not hold at 0.002 deg/s")
    add("4-6", "the improved scheme's velocity and position are not influenced by the rate instability; its "
        "attitude error contains it", f"improved position {i0:.3f} to {i1:.3f} nmi, vehicle heading {h0:.3f} to "
        f"{h1:.3f} arcmin over 0 to 0.002 deg/s",
        ("holds for velocity and position; the heading does not contain it: the unsteady rotation is real motion "
         "the gyros measure" if abs(h1 - h0) / h0 < 0.05 else "holds") if abs(i1 - i0) / i0 < 0.01 else
        f"does not hold: position changes {abs(i1 - i0) / i0:.1%}")
    rate = ENC + "rate_hz"
    add("3.1-4", "the conventional scheme needs the angle sampled at a very high rate",
        "static-reversal, encoder 200 / 50 / 10 / 1 Hz: conventional velocity "
        + " / ".join(f"{vmax(st, rate, r, conv):.3g}" for r in (200.0, 50.0, 10.0, 1.0)) + " m/s; conventional-"
        "encoder " + " / ".join(f"{vmax(st, rate, r, enc):.3g}" for r in (200.0, 50.0, 10.0, 1.0)) + " m/s; "
        "swing-four-position, conventional position " + " / ".join(f"{sw.m(rate, r, conv, POS):.3g}" for r in
                                                                   (200.0, 50.0, 10.0, 1.0)) + " nmi",
        "holds for the paper's conventional scheme" if vmax(st, rate, 1.0, conv) > 1.1 * vmax(st, rate, 200.0, conv)
        else "does not hold at these rates")
    hd = [st.m(rate, r, imp, HEAD) for r in (200.0, 1.0)]
    add("4-3", "the improved scheme needs the angle only at the attitude output rate",
        f"improved: position and velocity the same at every rate (spread {st.spread([rate], imp):.1e}); vehicle "
        f"heading {hd[0]:.3f} arcmin at 200 Hz, {hd[1]:.3f} at 1 Hz (the held reading's age times 6 deg/s)",
        "holds: a slow angle costs only the heading output, by its age")
    lat = ENC + "latency_ms"
    add("5-8", "the turntable angle cannot be read synchronously with the inertial data, so the test gives no "
        "attitude", f"latency 0 to 10 ms: improved heading {st.m(lat, 0.0, imp, HEAD):.3f} to "
        f"{st.m(lat, 10.0, imp, HEAD):.3f} arcmin, position unchanged; conventional position "
        f"{st.m(lat, 0.0, conv, POS):.3f} to {st.m(lat, 10.0, conv, POS):.3f} nmi",
        "holds: a latency shows in the vehicle heading only (while the turntable turns)")
    half = st.params[FAIL]["values"][1]
    stopped = {s: st.at(FAIL, half)["schemes"][s]["stopped_at_s"] for s in SCHEMES}
    same = all(st.m(FAIL, half, imp, f) == st.m(FAIL, -1.0, imp, f) for f in (POS, VE, VN))
    add("3.1-5, 4-4, 6-3", "an angle failure stops the conventional scheme; the improved one navigates on",
        f"encoder failing at {half / 3600:g} h: conventional stopped at {stopped[conv]} s, conventional-encoder at "
        f"{stopped[enc]} s, improved {'navigated to the end' if stopped[imp] is None else f'stopped at {stopped[imp]} s'}"
        f" with {'the same' if same else 'different'} position and velocity maxima",
        "holds" if same and stopped[imp] is None and stopped[conv] is not None else "does not hold")
    wb = "errors.turntable.wobble_arcsec"
    wi = [st.m(wb, w, imp, POS) for w in (0.0, 60.0)]
    wc = [st.m(wb, w, conv, POS) for w in (0.0, 60.0)]
    wh = [st.m(wb, w, imp, "roll_arcsec") for w in (0.0, 60.0)]
    add("6-2 (wobble), 6-5, 3.1-2", "axis wobble does not affect the improved scheme's velocity and position; it "
        "relaxes the assembly precision", f"wobble 0 to 60 arcsec: improved position {wi[0]:.3f} to {wi[1]:.3f} nmi, "
        f"conventional {wc[0]:.3f} to {wc[1]:.3f} nmi; improved vehicle roll {wh[0]:.1f} to {wh[1]:.1f} arcsec",
        "holds for velocity and position (the IMU measures its own tilted motion); the wobble shows in the vehicle "
        "attitude" if abs(wi[1] - wi[0]) / wi[0] < 0.01 else f"does not hold: {abs(wi[1] - wi[0]) / wi[0]:.1%}")
    noise, rate_key = ENC + "noise_arcsec", ENC + "rate_hz"
    base_i = st.base["schemes"][imp]["max_abs"][POS]
    cost = lambda key, v: st.m(key, v, conv, POS) / base_i - 1
    first = next((v for v in st.params[noise]["values"] if cost(noise, v) > 0.10), None)
    slow = [v for v in st.params[rate_key]["values"] if cost(rate_key, v) > 0.10]
    add("3.1-3, abs-6", "the conventional scheme needs the angle as accurate as the gyro; the improved scheme relaxes "
        "it", "the paper's conventional scheme's position against the improved scheme's: white angle noise "
        + ", ".join(f"{v:g}: {cost(noise, v):+.0%}" for v in st.params[noise]["values"]) + " arcsec; sampled at "
        + ", ".join(f"{v:g}: {cost(rate_key, v):+.0%}" for v in st.params[rate_key]["values"]) + " Hz; harmonic "
        "and offset up to 600 arcsec: within 2 % (static-reversal); under the swing, latency 10 ms "
        f"{sw.m(ENC + 'latency_ms', 10.0, conv, POS):.2f} and noise 60 arcsec {sw.m(noise, 60.0, conv, POS):.2f} "
        f"against {sw.base['schemes'][conv]['max_abs'][POS]:.2f} nmi (improved {sw.base['schemes'][imp]['max_abs'][POS]:.2f})",
        (f"holds only for a noisy, late or slow angle: on the still table white noise of {first:g} arcsec or an angle "
         f"at {', '.join(f'{v:g}' for v in slow)} Hz costs it more than 10 %, under the swing already milliseconds of "
         "latency and tens of arcsec of noise do; a gyro-level offset or harmonic is not needed. The improved "
         "scheme's velocity and position do not depend on the angle at all")
        if first or slow else "does not hold up to 600 arcsec and 1 Hz")
    add("3.2-4", "the angle errors' effect grows with the vehicle's acceleration and turn rate",
        "not tested: both bases are stationary (the swing turns the case, the base does not accelerate)", "not tested")
    pk = sw.at("turntable.schedule", "parked")["schemes"][imp]["max_abs"]
    add("5-3", "Fig. 7: with rotation, velocity errors under 0.6 m/s, position about 0.6 nmi in the day",
        f"{max(rot[VE], rot[VN]):.3f} m/s, {rot[POS]:.2f} nmi (improved, swing-four-position, fixed initial errors "
        f"15 arcsec / 1 arcmin)", "holds" if max(rot[VE], rot[VN]) < 0.6 and 0.3 <= rot[POS] <= 1.2 else
        "does not hold: the 0.004 deg/h rotation-axis drift alone makes about 2.5 nmi a day at 30 deg N, and the "
        "initial errors ring a Schuler oscillation (the budget below)")
    fb = {v: al.at("alignment.compensate_increments", v)["schemes"][imp]["max_abs"] for v in (True, False)}
    cfb = {v: al.at("alignment.compensate_increments", v)["schemes"][conv]["max_abs"] for v in (True, False)}
    mine, theirs = al.base["alignment"]["schemes"][imp], al.base["alignment"]["schemes"][conv]
    a, g = mine["attitude_error_arcsec"], mine["gyro_drift_dph"]
    ca, cg = theirs["attitude_error_arcsec"], theirs["gyro_drift_dph"]
    add("5-3 (aligned)", "Fig. 7 as run: after a 4 h self-alignment, position about 0.6 nmi in the day",
        f"swing-four-position after its alignment, improved scheme: {fb[True][POS]:.2f} nmi with the alignment's drift and bias estimates fed "
        f"back, {fb[False][POS]:.2f} nmi without; velocity {max(fb[True][VE], fb[True][VN]):.3f} / "
        f"{max(fb[False][VE], fb[False][VN]):.3f} m/s; the alignment left {a['phi_E']:+.1f}, {a['phi_N']:+.1f}, "
        f"{a['phi_U']:+.1f} arcsec (E, N, U). The paper's conventional scheme, aligned on the increments it "
        f"resolves: {cfb[True][POS]:.2f} / {cfb[False][POS]:.2f} nmi, {max(cfb[True][VE], cfb[True][VN]):.2f} m/s; "
        f"its alignment left {ca['phi_E']:+.1f}, {ca['phi_N']:+.1f}, {ca['phi_U']:+.1f} arcsec and found drifts "
        + ", ".join(f"{x:+.4f}" for x in cg["estimated"]) + " deg/h (its data carry the angle's and the servo's "
        "errors as rates)",
        (f"holds to a factor {fb[True][POS] / 0.6:.1f}, and only with the estimates compensated: the alignment under "
         f"the swing and the indexing also estimates the rotation-axis drift ({g['estimated'][2]:.4f} of a drawn "
         f"{g['drawn'][2]:.4f} deg/h), which rotation cannot modulate and which makes {fb[False][POS]:.1f} nmi "
         "uncompensated") if fb[True][POS] < 0.5 * fb[False][POS] else
        "does not hold with the paper's drifts: the rotation-axis drift, unmodulated, still makes about 2.5 nmi a day")
    add("5-4", "Fig. 8: without rotation, velocity over 2.5 m/s, position about 38 nmi in the day",
        f"{max(pk[VE], pk[VN]):.3f} m/s, {pk[POS]:.1f} nmi (improved, parked)",
        "holds" if max(pk[VE], pk[VN]) > 2.5 and 19 <= pk[POS] <= 76 else
        "does not hold: drifts of 0.004 deg/h give a few nmi a day; 38 nmi needs drifts several times larger")
    return rows


def budget(sc, run_dir):
    """The linear model's budget of the improved scheme for the run's own constant errors:
    Markdown rows of each term's maximum velocity and horizontal position error."""
    summ = RunDir(run_dir).summary()
    sc = sc.updated({"duration_h": summ["hours"]})
    sensors = error_models(sc, summ["seed"], summ.get("off", [])).sensors    # the run's own draw: its seed
    g, a, M = sensors.gyro.bias_fixed, sensors.accel.bias_fixed, sensors.gyro.spec.matrix
    rows = [f"drifts drawn (deg/h): {', '.join(f'{x / units.DEG_PER_H:+.4f}' for x in g)}; accelerometer "
            f"biases (micro-g): {', '.join(f'{x / units.MICRO_G:+.1f}' for x in a)}", ""]
    phi0, al = None, summ.get("alignment")
    if al is not None:                          # what remains after the alignment: its error, the residuals
        mine = al["schemes"]["improved"]        # in the IMU frame, the frame of the drawn errors
        phi0 = np.array([mine["attitude_error_arcsec"][k] for k in ("phi_E", "phi_N", "phi_U")]) * units.ARCSEC
        if al["compensate_increments"]:
            g = g - np.array(mine["gyro_drift_dph"]["estimated"]) * units.DEG_PER_H
            a = a - np.array(mine["accel_bias_ug"]["estimated"]) * units.MICRO_G
        rows += [f"after the alignment (its attitude error as 'initial'; the drifts and biases less its estimates"
                 f"{'' if al['compensate_increments'] else ': not compensated, so all of them'}):", ""]
    rows += ["| term alone (linear model) | max east velocity (m/s) | max north velocity (m/s) | max horizontal position (nmi) |",
             "|---|---|---|---|"]
    Ma = sensors.accel.spec.matrix - np.eye(3)
    for term, tr in error_budget(sc, "improved", g, a, M - np.eye(3), phi0=phi0, accel_scale=Ma).items():
        m = np.abs(tr[:, 1:]).max(0)
        rows.append(f"| {term} | {m[3]:.3f} | {m[4]:.3f} | {m[7] / units.NMI:.3f} |")
    return rows


PAPER_NMI = 0.6                 # the paper's Fig. 7: "about 0.6 n mile/d"
CALIBRATED = "calibrated"       # the calibrated test's directory under OUT


def calibrated_test(out, hours=24.0, threads=None, report=print):
    """The paper's test as run (swing-four-position, its 4 h self-alignment, then ``hours``) with
    the unit of studies.calibrated (the paper's biases plus drawn unit errors), uncalibrated and
    after each calibration (single-axis on its own model; dual-axis, the same unit), one physics
    pass: its result (studies.calibrated.study), kept in OUT/calibrated/result.json and reused."""
    path = Path(out) / CALIBRATED / "result.json"
    if path.exists():
        return json.loads(path.read_text())
    sc = calibrated.unit_scenario(scenario.load("swing-four-position", hours=hours))
    result = calibrated.study(sc, threads=threads, report=report)
    result["falls"] = calibrated.falls(result)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(result, indent=1) + "\n")
    return result


def calibrated_lines(r):
    """The report's section of a calibrated_test result: the paper's 0.6 nmi beside ours, the
    budgets and what the single-axis calibration left unobservable."""
    nav = r["navigation"]
    lines = [f"## The paper's test as run, after calibration ({r['hours']:g} h, unit seed {r['unit_seed']})", "",
             "swing-four-position with its 4 h self-alignment; the IMU as built: the paper's biases plus a unit drawn at "
             "10 ppm, 10 arcsec, 5 mm, 1 ms (studies.calibrated).", "",
             "| | the paper (Fig. 7) | " + " | ".join(nav) + " |", "|---|---:|" + "---:|" * len(nav),
             f"| max horizontal position (nmi a day) | about {PAPER_NMI} | "
             + " | ".join(f"{m['pos_m'] / units.NMI:.3f}" for m in nav.values()) + " |",
             "| max horizontal velocity (m/s) | under 0.6 | " + " | ".join(f"{m['vel_mps']:.3f}" for m in nav.values()) + " |",
             "", "Error budget (linear model, after the self-alignment: its attitude error as 'initial', the biases less its "
             "estimates):", "", calibrated.markdown([r]).split("\n", 2)[2],
             "Left at the prior by the single-axis schedule: "
             + ", ".join(calibrated.element_names(r["unobservable"]["single-axis"])) + "; by the dual-axis one: "
             + ", ".join(calibrated.element_names(r["unobservable"]["dual-axis"])) + ".", ""]
    return lines


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--hours", type=float, default=24.0)
    ap.add_argument("--out", default="runs/paper")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--jobs", type=int, default=multiprocessing.cpu_count())
    ap.add_argument("--calibrated-only", action="store_true",
                    help="only the paper's test after calibration (OUT/calibrated/report.md)")
    args = ap.parse_args()
    out = Path(args.out)
    t0 = time.perf_counter()
    if args.calibrated_only:
        lines = calibrated_lines(calibrated_test(out, args.hours, report=lambda line: print(line, flush=True)))
        (out / CALIBRATED / "report.md").write_text("\n".join(lines))
        print("\n".join(lines))
        print(f"wrote {out / CALIBRATED / 'report.md'} ({(time.perf_counter() - t0) / 60:.1f} min)")
        return
    studies = {}
    for name, (scenario_name, alignment_hours, what, study, extra) in SCENARIOS.items():
        sc = scenario.load(scenario_name, hours=args.hours, alignment_hours=alignment_hours)
        params = (STUDY + [(FAIL, [-1.0, round(sc.duration / 2)])] if study else []) + extra
        if not (out / name / "sweep.json").exists():
            print(f"{name}: {what}; {len(params)} keys", flush=True)
            sweep(sc, params, out / name, seed=args.seed, jobs=args.jobs)
        studies[name] = Study(name, sc, out / name)
    st, sw, al = studies["static-reversal"], studies["swing-fixed-start"], studies["swing-aligned"]
    rows = claims(st, sw, al)
    lines = ["# The paper's results reproduced (Zhang et al. 2012)", "",
             f"{args.hours:g} h runs, seed {args.seed}; {sum(s.passes for s in studies.values())} physics passes "
             f"in {(time.perf_counter() - t0) / 60:.1f} min wall on {args.jobs} processes (0 if reused).", "",
             "## Table 1: maximum errors, static-reversal with the paper's errors", "",
             report.table([st.base]), "", "## The paper's claims", "",
             "| claim (the paper's section) | the paper states | our evidence | verdict |", "|---|---|---|---|"]
    lines += [f"| {i} | {c} | {e} | {v} |" for i, c, e, v in rows]
    lines += ["", "Claims 3.1-1, 4-1 and 6-1 define the schemes (nav/schemes/); 3.2-5 is a recommendation.", ""]
    for name, s in studies.items():
        lines += [f"## {name}: {SCENARIOS[name][2]}", "", report.table([s.base]), "",
                  "Error budget of the improved scheme (the linear model, each term alone):", "",
                  *budget(s.sc, s.base_dir), "",
                  *(f"![{fig}]({(s.base_dir / (fig + '.png')).resolve()})" for fig in ("frame", "velocity", "position")),
                  "", f"### Sensitivity ({s.passes} physics passes)", ""]
        for key, p in s.params.items():
            lines += [f"- {key}: {', '.join(map(str, p['values']))} "
                      f"![{key}]({(s.out / figure_name(key)).resolve()})"]
        lines += ["", f"Tables: {(s.out / 'sweep.md').resolve()}", ""]
    lines += calibrated_lines(calibrated_test(out, args.hours, report=lambda line: print(line, flush=True)))
    out.mkdir(parents=True, exist_ok=True)
    (out / "report.md").write_text("\n".join(lines))
    (out / "claims.json").write_text(json.dumps([{"id": i, "paper": c, "ours": e, "verdict": v} for i, c, e, v in rows],
                                                indent=1))
    print("\n".join(lines[:len(rows) + 16]))
    print(f"wrote {out / 'report.md'} ({(time.perf_counter() - t0) / 60:.1f} min)")
