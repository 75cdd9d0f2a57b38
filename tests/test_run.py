"""`rotsins run`, `compare` and `sweep` end to end: real physics, real files, real processes.

Short runs here; the 2 h runs (their summary.json validated against the schema) are slow tests.
"""

import json
import signal
import subprocess
import sys
import time
from importlib import resources

import h5py
import jsonschema
import numpy as np
import pytest

from rotsins_mj import scenario, units
from rotsins_mj.cli import main
from rotsins_mj.earth import radii
from rotsins_mj.jobs.run import run
from rotsins_mj.nav.schemes import SCHEMES
from conftest import cli

SCHEMA = json.loads(resources.files("rotsins_mj").joinpath("io/summary.schema.json").read_text())
RUN_FILES = {"summary.json", "report.md", "playback.h5", "evaluation.h5", "attitude.png", "frame.png",
             "velocity.png", "position.png", "motion.png"}


@pytest.fixture(scope="module")
def short_runs(tmp_path_factory):
    """Two finished runs of 3 simulated minutes: swing-four-position with its full-rate dataset
    (--dataset), and static-reversal as a run writes by default."""
    base = tmp_path_factory.mktemp("runs")
    dirs = {}
    for name, flags in (("swing-four-position", ["--dataset", "--alignment-hours", "0"]), ("static-reversal", [])):
        dirs[name] = base / name
        assert main(["run", name, "--hours", "0.05", "--out", str(dirs[name]), "--quiet", *flags]) == 0
    return dirs


def test_run_writes_every_output(short_runs):
    for name, d in short_runs.items():
        full = name == "swing-four-position"                 # written with --dataset
        assert {p.name for p in d.iterdir()} == RUN_FILES | ({"run.h5"} if full else set())
        summ = json.loads((d / "summary.json").read_text())
        jsonschema.validate(summ, SCHEMA)
        assert summ["scenario"] == name and summ["hours"] == pytest.approx(0.05)
        lin = {k: v["linear_max_abs"] for k, v in summ["schemes"].items()}
        assert all(lin[k].keys() == summ["schemes"][k]["max_abs"].keys() for k in lin)
        for k in ("vel_east_mps", "vel_north_mps", "pos_north_m", "pos_east_m", "pos_nmi"):
            assert lin["conventional-encoder"][k] == pytest.approx(lin["improved"][k], rel=1e-12)
        report = (d / "report.md").read_text().splitlines()
        first_section = next(i for i, line in enumerate(report) if line.startswith("## "))
        assert "Maximum absolute errors" in report[first_section]
        assert report[first_section + 2].startswith("| error | " + " | ".join(SCHEMES) + " |")
        with h5py.File(d / "playback.h5") as f:
            assert f.attrs["complete"]
        if not full:
            continue
        with h5py.File(d / "run.h5") as f:
            assert f.attrs["complete"]
            n = f["time"].shape[0]
            for scheme in ("conventional", "improved"):
                assert f[f"nav/{scheme}/q_nb"].shape == (n, 4)
            assert f["nav/improved/q_ns"].shape == (n, 4)
            # the summary's maxima are those of the navigation output stored beside the truth
            lat = f["truth/lla"][:, 0]
            d_north = (f["nav/improved/lla"][:, 0] - lat) * (radii(lat)[0] + f["truth/lla"][:, 2])
        assert np.abs(d_north).max() == pytest.approx(summ["schemes"]["improved"]["max_abs"]["pos_north_m"], rel=1e-9)


def test_the_evaluation_is_streamed_every_second_to_the_runs_end(short_runs):
    """evaluation.h5's series go to the file as the run goes (the command's memory flat whatever
    the run's length): each scheme's rows every 1 s from the navigation's start to its end, in
    order, none lost or twice, the last the summary's final values (the vehicle's columns)."""
    from rotsins_mj.jobs.report import FIELDS
    d = short_runs["swing-four-position"]
    summ = json.loads((d / "summary.json").read_text())
    with h5py.File(d / "evaluation.h5") as f:
        assert f.attrs["complete"]
        for scheme, s in summ["schemes"].items():
            rows = f[f"{scheme}/series"][()]
            np.testing.assert_array_equal(rows[:, 0], np.arange(0.0, 0.05 * 3600 + 1))
            final = [s["final"][k] * scale for k, _, _, scale in FIELDS[:8]]
            np.testing.assert_allclose(rows[-1, 1:9], final, rtol=1e-12)


def test_figures_label_their_axes(short_runs, tmp_path):
    """Every panel of every run figure has a y label with units and a legend (report.save
    refuses otherwise), and the figures are PNG images of a readable size."""
    from rotsins_mj.jobs.report import figures
    from rotsins_mj.io.run_dir import read_evaluation
    d = short_runs["swing-four-position"]
    evaluation, motion = read_evaluation(d / "evaluation.h5")
    sc = scenario.load("swing-four-position", hours=0.05, alignment_hours=0)
    panels = figures(tmp_path, sc, {k: v[0] for k, v in evaluation.items()}, {k: v[1] for k, v in evaluation.items()}, motion)
    assert set(panels) == {"attitude", "frame", "velocity", "position", "motion"}
    for name, ps in panels.items():
        for xlabel, ylabel, legend in ps:
            assert ylabel.endswith(")") and legend
        assert ps[-1][0] in ("time (h)", "time (min)")
        assert (tmp_path / f"{name}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert any("linear model" in entry for entry in panels["frame"][0][2])
    assert not any("linear model" in entry for entry in panels["attitude"][0][2])


def _evaluation(d):
    from rotsins_mj.io.run_dir import read_evaluation
    evaluation, motion = read_evaluation(d / "evaluation.h5")
    return {k: v[0] for k, v in evaluation.items()}, {k: v[1] for k, v in evaluation.items()}, motion


def _overlaps(a, b):
    return a.x0 < b.x1 and b.x0 < a.x1 and a.y0 < b.y1 and b.y0 < a.y1


def test_every_figure_has_one_legend_outside_its_panels_and_its_scenario_in_the_title(short_runs):
    """The run's figures as matplotlib builds them: the title starts with the scenario's name,
    no panel has a legend of its own, and the figure's one legend, drawn, overlaps no panel.
    The vehicle's attitude has no linear model (it holds the mount's deflection, which the
    model does not predict) and its legend's title says so."""
    import matplotlib.pyplot as plt
    from rotsins_mj.jobs import report
    series, linear, motion = _evaluation(short_runs["swing-four-position"])
    sc = scenario.load("swing-four-position", hours=0.05, alignment_hours=0)
    figs = {"attitude": report.error_plot(f"{sc.name}: vehicle attitude errors", series, None, (1, 0, 2),
                                          note=report.ATTITUDE_NOTE),
            "position": report.error_plot(f"{sc.name}: vehicle position errors", series, linear, (5, 6, 7)),
            "motion": report.motion_plot(f"{sc.name}: truth motion", motion, sc.turntable.axes)}
    for name, fig in figs.items():
        assert fig.get_suptitle().startswith("swing-four-position: "), name
        assert len(fig.legends) == 1 and not any(ax.get_legend() for ax in fig.axes), name
        fig.canvas.draw()
        box = fig.legends[0].get_window_extent()
        assert not any(_overlaps(box, ax.get_window_extent()) for ax in fig.axes), name
    assert "mount's deflection" in figs["attitude"].legends[0].get_title().get_text()
    assert not any("linear model" in line.get_label() for ax in figs["attitude"].axes for line in ax.get_lines())
    for fig in figs.values():
        plt.close(fig)


def test_coinciding_schemes_are_both_drawn_and_said_to_coincide(short_runs):
    """The conventional scheme on the encoder's angle and the improved one navigate alike (the
    short run's position errors within COINCIDE of the span, less than a pixel): both curves are
    in every panel, the earlier drawn wider and paler beneath (its line width and alpha differ),
    and its legend entry says which it equals; the conventional scheme, which does not coincide,
    is drawn and labelled plainly. Its linear prediction likewise."""
    import matplotlib.pyplot as plt
    from rotsins_mj.jobs import report
    series, linear, _ = _evaluation(short_runs["swing-four-position"])
    cols = (5, 6, 7)
    assert report.coincidence(series["conventional-encoder"], series["improved"], cols) <= report.COINCIDE
    assert report.coincidence(series["conventional"], series["improved"], cols) > report.COINCIDE
    fig = report.error_plot("swing-four-position: vehicle position errors", series, linear, cols)
    for ax in fig.axes:
        lines = {line.get_label(): line for line in ax.get_lines()}
        under = next(v for k, v in lines.items() if k.startswith("conventional-encoder (= improved"))
        top, plain = lines["improved"], lines["conventional"]
        assert under.get_linewidth() > top.get_linewidth() and under.get_alpha() < 1.0 and top.get_alpha() is None
        assert plain.get_linewidth() == top.get_linewidth()
        assert any(k.startswith("conventional-encoder, linear model (= improved's") for k in lines)
    entries = [t.get_text() for t in fig.legends[0].get_texts()]
    assert len(entries) == 6 and "conventional" in entries and "improved" in entries
    plt.close(fig)


def test_coincidence_is_the_largest_difference_over_the_span():
    """report.coincidence: identical curves 0; one shifted by 1 % of its span 0.01 in that
    panel, the worst panel's counted; different gaps (NaN) or times never coincide."""
    from rotsins_mj.jobs.report import coincidence
    t = np.arange(100.0)
    a = np.column_stack([t, np.sin(t / 10), 5 * np.cos(t / 7)])
    b = a.copy()
    assert coincidence(a, b, (0, 1)) == 0.0
    b[:, 2] += 0.01 * np.ptp(a[:, 2])
    assert coincidence(a, b, (0, 1)) == pytest.approx(0.01)
    assert coincidence(a, b, (0,)) == 0.0
    b = a.copy()
    b[:3, 1] = np.nan
    assert coincidence(a, b, (0,)) == np.inf
    b = a.copy()
    b[:, 0] += 1.0
    assert coincidence(a, b, (0,)) == np.inf


def test_motion_figure_shows_a_short_window_beside_the_whole_one(short_runs):
    """motion.png: the left panels span at most MOTION_ZOOM_S (where a 10 s roll period is some
    ten cycles, not a band), the right ones the whole motion window, the swing there as filled
    envelopes."""
    import matplotlib.pyplot as plt
    from rotsins_mj.jobs import report
    _, _, motion = _evaluation(short_runs["swing-four-position"])
    fig = report.motion_plot("swing-four-position: truth motion", motion, ("z",))
    left, right = fig.axes[0], fig.axes[1]
    t = np.concatenate([line.get_xdata() for line in left.get_lines()])
    assert t.max() - t.min() <= report.MOTION_ZOOM_S + 0.2
    assert right.get_xlim()[1] >= 0.99 * motion[-1, 0] / 60
    assert len(right.collections) >= 3                              # the three envelopes
    plt.close(fig)


def test_figure_envelope_keeps_every_pixel_columns_extremes():
    """A 24 h series drawn through report.envelope: in each run of rows (a pixel column's worth)
    the lowest and highest values survive, in time order, and the ends of the curve stay."""
    from rotsins_mj.jobs.report import envelope
    rng = np.random.default_rng(3)
    x = np.arange(86_412) / 3600.0
    y = np.cumsum(rng.standard_normal(len(x)))
    ex, ey = envelope(x, y, bins=1000)
    assert len(ey) < len(y) / 15 and np.all(np.diff(ex) >= 0)
    assert (ex[0], ey[0], ex[-1], ey[-1]) == (x[0], y[0], x[-1], y[-1])
    m = len(y) // 1000
    runs = y[:m * 1000].reshape(1000, m)
    kept = np.searchsorted(x, ex)
    for b in rng.choice(1000, 50, replace=False):
        inside = ey[(kept >= b * m) & (kept < (b + 1) * m)]
        assert inside.min() == runs[b].min() and inside.max() == runs[b].max()
    assert len(envelope(x[:3000], y[:3000], bins=1000)[1]) == 3000      # under four rows a run: as it is


def test_ideal_run_closes_in_the_summary(tmp_path):
    """--ideal: no sensor error and perfect alignment; the improved scheme's integrated frame,
    velocity and position then close to the core pipeline's bounds (0.01 arcsec, 2e-4 m/s,
    0.2 m), while the vehicle attitude error is the mount's deflection, which no scheme sees."""
    sc = scenario.load("swing-four-position", hours=0.1, alignment_hours=0)
    summ = run(sc, tmp_path / "ideal", ideal=True, dataset=True, progress=False)
    imp = summ["schemes"]["improved"]
    assert max(imp["integrated_frame_max_arcsec"].values()) < 0.01
    assert max(imp["max_abs"]["vel_east_mps"], imp["max_abs"]["vel_north_mps"]) < 2e-4
    assert max(imp["max_abs"]["pos_north_m"], imp["max_abs"]["pos_east_m"]) < 0.2
    with h5py.File(tmp_path / "ideal" / "run.h5") as f:
        hinge = np.abs(f["truth/mount"][:, 3:5]).max(0) / units.ARCSEC   # about x (pitch), y (roll)
    assert imp["max_abs"]["pitch_arcsec"] == pytest.approx(hinge[0], rel=0.25)
    assert imp["max_abs"]["roll_arcsec"] == pytest.approx(hinge[1], rel=0.25)


@pytest.mark.parametrize("threads", [1, 2])
def test_interrupt_leaves_outputs_marked_incomplete(tmp_path, threads):
    """Ctrl-C stops the run and marks its outputs incomplete, with the physics parallel in time
    too (its running segments stop at their next block)."""
    out = tmp_path / "interrupted"
    # as from a terminal: SIGINT at its default (a shell's background job, CI's perhaps, ignores it)
    p = subprocess.Popen([sys.executable, "-m", "rotsins_mj.cli", "run", "static-reversal", "--hours", "2",
                          "--threads", str(threads), "--out", str(out), "--dataset"], stderr=subprocess.PIPE, text=True,
                         preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))
    deadline = time.monotonic() + 120
    while not (out / "run.h5.part").exists() and time.monotonic() < deadline:
        time.sleep(0.2)
    time.sleep(3.0)                                    # into the physics
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=30)                 # how soon: scripts/bench_interrupt.py
    assert p.returncode == 130
    assert "marked incomplete" in err and "Traceback" not in err
    assert "interrupted at" in (out / "INCOMPLETE").read_text()
    assert not (out / "summary.json").exists() and not (out / "run.h5").exists()
    with h5py.File(out / "run.h5.part") as f:
        assert not f.attrs["complete"]


def test_compare_and_its_bad_input(short_runs, tmp_path, capsys):
    dirs = [str(d) for d in short_runs.values()]
    assert main(["compare", *dirs, "--out", str(tmp_path / "cmp")]) == 0
    printed = capsys.readouterr().out
    assert "conventional (swing-four-position)" in printed and "improved (static-reversal)" in printed
    assert {"compare.md", "compare_attitude.png", "compare_velocity.png", "compare_position.png"} <= \
        {p.name for p in (tmp_path / "cmp").iterdir()}
    (tmp_path / "empty").mkdir()
    incomplete = tmp_path / "partial"
    incomplete.mkdir()
    (incomplete / "INCOMPLETE").write_text("run of x interrupted at 0.1 h of 2 h\n")
    for bad, says in ((tmp_path / "nothing", "not a run directory"), (tmp_path / "empty", "no summary.json"),
                      (incomplete, "incomplete")):
        assert main(["compare", str(bad), "--out", str(tmp_path / "cmp2")]) == 2
        err = capsys.readouterr().err
        assert says in err and len(err.strip().splitlines()) == 1


def test_sweep_shows_the_encoder_sensitivity_on_one_physics_pass(tmp_path, capsys):
    """Three encoder errors: a key that does not enter the physics is swept on one physics pass.
    The improved scheme's velocity and position never see the encoder (the same bytes for every
    value); its heading error grows with the encoder's once-per-revolution error, to within the
    run's other heading errors; each value's summary is that of its own run, to the bit."""
    out = tmp_path / "sweep"
    key = "errors.encoder.harmonics.0.amplitude_arcsec"
    assert main(["sweep", "static-reversal", "--hours", "0.02", "--param", f"{key}=10,60,600",
                 "--jobs", "2", "--out", str(out)]) == 0
    res = json.loads((out / "sweep.json").read_text())
    assert res["physics_passes"] == 1 and [p["key"] for p in res["params"]] == [key]
    res = res["params"][0]
    alone = run(scenario.load("static-reversal", hours=0.02).updated(
        {"errors": {"encoder": {"harmonics": [{"order": 1, "amplitude_arcsec": 60.0}]}}}), tmp_path / "alone",
        progress=False, playback=False)
    assert res["runs"][1]["schemes"] == alone["schemes"]
    imp = [r["schemes"]["improved"]["max_abs"] for r in res["runs"]]
    for k in ("vel_east_mps", "vel_north_mps", "pos_nmi"):
        assert imp[0][k] == imp[1][k] == imp[2][k]
    heading = np.array([m["heading_arcmin"] for m in imp])
    assert heading[2] - heading[0] == pytest.approx((600 - 10) / 60, rel=0.1)
    assert (out / f"sweep-{key}.png").exists() and "| 600 |" in (out / "sweep.md").read_text()
    assert main(["sweep", "static-reversal", "--param", "errors.encoder.nosuch=1,2"]) == 2
    assert "no key 'nosuch' in errors.encoder (allowed: offset_arcsec" in capsys.readouterr().err


def test_sweep_of_several_keys_shares_the_physics(tmp_path):
    """Two encoder keys and a physics key, each alone: the encoder keys' values ride on one pass
    (the scenario's own value of a key, here offset 0, runs once for both keys), the wobble's
    value on its own, the two passes on two worker processes, and the wobble reaches the vehicle
    attitude; each key gets its table and figure, and a value's summary is its own run's."""
    out = tmp_path / "sweep"
    assert main(["sweep", "static-reversal", "--hours", "0.005", "--param", "errors.encoder.offset_arcsec=0,60",
                 "--param", "errors.encoder.latency_ms=0,10", "--param", "errors.turntable.wobble_arcsec=60",
                 "--jobs", "2", "--out", str(out)]) == 0
    res = json.loads((out / "sweep.json").read_text())
    assert res["physics_passes"] == 2
    assert len([d for d in out.iterdir() if d.is_dir()]) == 4                # 0 of both keys is one run
    offset, latency, wobble = res["params"]
    assert offset["runs"][0] == latency["runs"][0]
    assert len(set(offset["worker_pids"] + wobble["worker_pids"])) == 2      # the two passes in parallel
    assert wobble["runs"][0]["schemes"]["improved"]["max_abs"] != offset["runs"][0]["schemes"]["improved"]["max_abs"]
    imp = lambda p, k: p["runs"][k]["schemes"]["improved"]["max_abs"]
    conv = lambda p, k: p["runs"][k]["schemes"]["conventional"]["max_abs"]
    assert imp(latency, 1)["pos_nmi"] == imp(latency, 0)["pos_nmi"]          # the improved scheme: angle-free
    assert conv(latency, 1)["pos_nmi"] != conv(latency, 0)["pos_nmi"]        # the paper's conventional: not
    md = (out / "sweep.md").read_text()
    for key in ("errors.encoder.offset_arcsec", "errors.encoder.latency_ms", "errors.turntable.wobble_arcsec"):
        assert f"## {key}" in md and (out / f"sweep-{key}.png").exists()
    assert main(["sweep", "static-reversal", "--param", "errors.encoder.offset_arcsec=1", "--param",
                 "errors.encoder.offset_arcsec=2", "--out", str(tmp_path / "twice")]) == 2


@pytest.mark.slow
@pytest.mark.parametrize("name", ["swing-four-position", "static-reversal"])
def test_two_hour_runs_validate(name, tmp_path):
    assert main(["run", name, "--hours", "2", "--out", str(tmp_path / name), "--quiet"]) == 0
    jsonschema.validate(json.loads((tmp_path / name / "summary.json").read_text()), SCHEMA)


def test_schemes_option_runs_only_those(tmp_path):
    """--schemes names the schemes of a run: its summary, report and playback hold those alone."""
    out = tmp_path / "two"
    assert main(["run", "static-reversal", "--hours", "0.002", "--schemes", "improved,conventional", "--out",
                 str(out), "--quiet"]) == 0
    summ = json.loads((out / "summary.json").read_text())
    assert list(summ["schemes"]) == ["conventional", "improved"]            # the registry's column order
    assert "| error | conventional | improved |" in (out / "report.md").read_text()
    with h5py.File(out / "playback.h5") as f:
        assert sorted(f["nav"]) == ["conventional", "improved"]


def test_off_switches_terms_for_a_run_and_the_summary_records_them(tmp_path):
    out = tmp_path / "off"
    r = cli("run", "swing-four-position", "--hours", 0.005, "--alignment-hours", 0, "--off", "gyro.arw", "--off", "accel.vrw", "--out", out,
            "--quiet")
    assert r.returncode == 0, r.stderr
    summ = json.loads((out / "summary.json").read_text())
    jsonschema.validate(summ, SCHEMA)
    assert summ["off"] == ["accel.vrw", "gyro.arw"]
    report = (out / "report.md").read_text()
    assert report.splitlines()[0].endswith("terms switched off: accel.vrw, gyro.arw")
    assert "| gyro.arw_dpsh | 0 |" in report and "| accel.vrw_ug_per_sqrthz | 0 |" in report
    assert "## The errors drawn for this run" in report and "| gyro drift (deg/h) |" in report
    for bad, says in ((["--off", "gyro.noise"], "--off gyro.noise: not an error term"),
                      (["--compress"], "--compress applies to the full-rate dataset: add --dataset")):
        r = cli("run", "swing-four-position", "--hours", 0.05, "--alignment-hours", 0, "--out", tmp_path / "bad", *bad)
        assert r.returncode == 2 and says in r.stderr.strip().splitlines()[-1], r.stderr
    assert not (tmp_path / "bad").exists()


def test_an_encoder_that_fails_stops_both_conventional_schemes_in_the_summary(tmp_path):
    """The encoder stops at 30 s of a 72 s run: the improved scheme navigates to the end (its
    position is still there), both conventional schemes stop at the first missing reading, and
    the summary and the report say when."""
    base = scenario.load("static-reversal", hours=0.02)
    tab = {**base.resolved, "errors": {**base.resolved["errors"],
                                       "encoder": {**base.resolved["errors"]["encoder"], "fail_after_s": 30.0}}}
    summ = run(scenario.from_dict(tab), tmp_path / "fail", progress=False, playback=False)
    at = {k: s["stopped_at_s"] for k, s in summ["schemes"].items()}
    assert at["improved"] is None and summ["schemes"]["improved"]["final"]["pos_nmi"] is not None
    for name in ("conventional", "conventional-encoder"):
        assert at[name] == pytest.approx(30.0, abs=1.0 / 200) and summ["schemes"][name]["final"]["pos_nmi"] is None
    report = (tmp_path / "fail" / "report.md").read_text()
    assert "Navigation stopped (the encoder gave no reading): conventional at 30" in report
    assert "improved navigated to the end" in report


def test_a_run_with_a_self_alignment_navigates_from_its_end(aligned_run):
    """An [alignment] table: the physics covers the alignment and the navigation; every output
    holds the navigation from the alignment's last epoch (NaN before); the summary's alignment
    block validates with one alignment per scheme, each in its frame, and hours is the
    navigation's time. The turntable parked, the schemes' frames differ from the IMU's by a fixed
    turn about the vertical axis, which the filter (its priors and noise the same on both
    horizontal axes) carries through: their alignments agree."""
    sc, out, summ = aligned_run
    jsonschema.validate(summ, SCHEMA)
    assert summ["hours"] == pytest.approx(0.01) and sc.duration == pytest.approx(0.06 * 3600)
    a = summ["alignment"]["schemes"]
    assert a.keys() == set(SCHEMES) and a["conventional"]["frame"] != a["improved"]["frame"]
    for name in SCHEMES:
        for k, v in a["improved"]["attitude_error_arcsec"].items():
            assert a[name]["attitude_error_arcsec"][k] == pytest.approx(v, abs=1e-3), name
    assert (out / "alignment.png").exists() and "## Self-alignment" in (out / "report.md").read_text()
    with h5py.File(out / "playback.h5") as f:
        t, q = f["time"][:], f["nav/improved/q_nb"][:]
    assert np.isnan(q[t < sc.nav_start]).all() and np.isfinite(q[t >= sc.nav_start]).all()
