"""Refusals: a write the machine refuses part way (a file size limit, RLIMIT_FSIZE on the command's
process: no root and no full disk needed) in a sweep, an export or a Monte Carlo batch is one line
naming the file and the cause, exit 2, no crash and no partial output; and the input checks that
run before anything is created: an existing dataset file, a seed out of range, an MJCF that
MuJoCo compiles but cannot simulate, a scenario's missing keys (all in one line) and its
duration_h under --hours, compare's inputs, the viewer's --host off loopback, a calibration file
that is not one whole, or is of another model."""

import json
import resource
import signal
import subprocess

import h5py
import pytest

from conftest import ROTSINS, cli, write_calibration
from rotsins_mj import scenario
from rotsins_mj.studies import DUAL_AXIS
from rotsins_mj.sim.model import DEFAULT_MODEL


def _limited(nbytes):
    """A preexec_fn: files of at most ``nbytes``; SIGXFSZ ignored, so a write past it fails with
    EFBIG (Python ignores it already; said here for any other process)."""
    def limit():
        resource.setrlimit(resource.RLIMIT_FSIZE, (nbytes, nbytes))
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    return limit


def _limited_rotsins(nbytes, *args):
    return subprocess.run(ROTSINS + [str(a) for a in args], capture_output=True, text=True, timeout=300,
                          preexec_fn=_limited(nbytes))


def _one_line(r):
    """The refusal's one line (exit 2, nothing else on stderr, no traceback, no crash)."""
    assert r.returncode == 2, (r.returncode, r.stderr[-3000:])
    lines = [ln for ln in r.stderr.replace("\r", "\n").splitlines() if ln.strip() and "%|" not in ln]
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr[-3000:]
    return lines[0]


def _files(d):
    """The files below ``d`` (relative paths), but a run directory's INCOMPLETE marker."""
    return sorted(str(p.relative_to(d)) for p in d.rglob("*") if p.is_file() and p.name != "INCOMPLETE")


# -- writes that fail part way -------------------------------------------------------------------

@pytest.mark.parametrize("param", ["errors.encoder.noise_arcsec=1,10",
                                   pytest.param("turntable.rate_dps=5,7", marks=pytest.mark.slow)])
def test_a_sweep_under_a_file_size_limit(tmp_path, param):
    """The issue's reproduction, shortened: each run's evaluation.h5 (about 75 kB for 0.02 h) is
    past a 16 kB limit. Before, HDF5 failed to flush at its close and the interpreter's teardown
    crashed (exit 139) with h5py tracebacks and evaluation.h5.part left; with a key that enters
    the physics (worker processes, a slow test) an 80-line traceback. The same sweep unlimited,
    shorter and of its first value alone, first compiles the kernels it needs: their cache files are past the limit too
    (numba then fails the command with an OSError that names no file)."""
    warm = subprocess.run(ROTSINS + ["sweep", "static-reversal", "--param", param.split(",")[0], "--hours", "0.002",
                                     "--alignment-hours", "0", "--out", str(tmp_path / "warm")], capture_output=True)
    assert warm.returncode == 0, warm.stderr[-2000:]
    r = _limited_rotsins(16_000, "sweep", "static-reversal", "--param", param, "--hours", 0.02,
                         "--alignment-hours", 0, "--out", tmp_path / "sw")
    line = _one_line(r)
    assert "evaluation.h5" in line and "File too large" in line, line
    assert _files(tmp_path / "sw") == [] and not list(tmp_path.glob("*.part")), _files(tmp_path / "sw")
    for d in (tmp_path / "sw").iterdir():
        assert "failed" in (d / "INCOMPLETE").read_text()


def test_an_export_under_a_file_size_limit_leaves_none_of_its_files(short_dataset, tmp_path):
    """A limit between the sizes of the CSV export's files: the first ones are written, a later
    one fails. Before: "cannot write (File too large)" without a name, and the files written
    before it left (2 of 5 CSVs)."""
    whole = tmp_path / "whole"
    assert cli("export", short_dataset, "--format", "csv", "--out", whole).returncode == 0
    sizes = [(whole / n).stat().st_size for n in ("imu.csv", "imu_ideal.csv", "errors.csv", "truth.csv")]
    limit = max(sizes[:2]) + 1
    assert limit < max(sizes[2:]), sizes                  # the premise: some are written before one fails
    r = _limited_rotsins(limit, "export", short_dataset, "--format", "csv", "--out", tmp_path / "ex")
    line = _one_line(r)
    big = ("errors.csv", "truth.csv")[sizes[2] < limit]
    assert f"{tmp_path / 'ex' / big}" in line and "File too large" in line, line
    assert sorted(p.name for p in tmp_path.iterdir()) == ["whole"]


def test_a_monte_carlo_batch_under_a_file_size_limit(run_dir, tmp_path):
    """The batch's truth.h5 (0.98 MB for 0.003 h) past a 0.5 MB limit: one line naming it, no
    .part left."""
    r = _limited_rotsins(500_000, "dataset", "static-reversal", "--hours", 0.003, "--alignment-hours", 0, "--monte-carlo", 2,
                         "--out", tmp_path / "mc")
    line = _one_line(r)
    assert "truth.h5" in line and "File too large" in line, line
    assert not list(tmp_path.rglob("*.part")) and not list(tmp_path.rglob("*.h5")), _files(tmp_path)


@pytest.mark.parametrize("suffix, frames", [pytest.param(".mp4", ["--seconds", 4], marks=pytest.mark.slow),  # ffmpeg: slow
                                             (".gif", ["--seconds", 1, "--width", 320, "--height", 180])])
def test_a_render_under_a_file_size_limit(short_dataset, tmp_path, suffix, frames):
    """4 s at 10 fps (1280 x 720) is 18 kB of MP4, and 1 s at 10 fps of 320 x 180 30 kB of GIF;
    the limit is 8 kB. Before: the MP4 exit 0 with a truncated, unplayable file (imageio does not
    check ffmpeg's exit), the GIF a line without the file's name and the writer's tracebacks at
    its deallocation."""
    out = tmp_path / f"v{suffix}"
    r = _limited_rotsins(8_000, "render", short_dataset, "--out", out, *frames, "--fps", 10, "--quiet")
    line = _one_line(r)
    assert str(out) in line and ("File too large" in line or "ffmpeg could finish" in line), line
    assert list(tmp_path.iterdir()) == []


# -- input refused before anything is created ----------------------------------------------------

def test_dataset_refuses_an_existing_file(tmp_path):
    """Like a run's --out (a non-empty directory is refused; no command has an overwrite flag).
    Before: exit 0 and the file replaced."""
    out = tmp_path / "f.txt"
    out.write_text("mine")
    r = cli("dataset", "static-reversal", "--hours", 0.001, "--out", out, "--quiet")
    assert r.returncode == 2 and "already exists" in r.stderr and str(out) in r.stderr, r.stderr
    assert out.read_text() == "mine" and sorted(p.name for p in tmp_path.iterdir()) == ["f.txt"]


@pytest.mark.parametrize("flag", ["--seed", "--unit-seed"])
@pytest.mark.parametrize("seed", ["-1", str(2**63), str(2**80), "x"])
@pytest.mark.parametrize("command", ["run", "dataset", "sweep", "monte-carlo"])
def test_a_seed_outside_0_to_2_63_is_refused_before_anything(tmp_path, command, seed, flag):
    """Before: a traceback (numpy's SeedSequence, or HDF5's int64 seed attribute), exit 1 and
    INCOMPLETE left. The unit's seed (unit.seed) takes the same range."""
    out = tmp_path / "out"
    r = cli(*_command(command, out), "--hours", 0.001, flag, seed)
    assert r.returncode == 2 and f"{flag} " in r.stderr and "Traceback" not in r.stderr, r.stderr
    assert list(tmp_path.iterdir()) == []


def _command(command, out, scenario="static-reversal"):
    """The arguments of a command that writes ``out``: run, dataset, sweep or a Monte Carlo batch
    (with --nav: "monte-carlo-nav")."""
    return {"run": ["run", scenario, "--out", out],
            "dataset": ["dataset", scenario, "--out", out],
            "sweep": ["sweep", scenario, "--param", "turntable.rate_dps=5,7", "--out", out],
            "monte-carlo": ["dataset", scenario, "--monte-carlo", 2, "--out", out],
            "monte-carlo-nav": ["dataset", scenario, "--monte-carlo", 2, "--nav", "--out", out]}[command]


def test_the_largest_seed_is_taken(tmp_path):
    out = tmp_path / "d.h5"
    assert cli("dataset", "static-reversal", "--hours", 0.001, "--seed", 2**63 - 1, "--out", out,
               "--quiet").returncode == 0
    with h5py.File(out) as f:
        assert int(f.attrs["seed"]) == 2**63 - 1


def _model_scenario(tmp_path, model_text):
    model = tmp_path / "m.xml"
    model.write_text(model_text.replace('file="', f'file="{DEFAULT_MODEL.parent}/'))
    toml = tmp_path / "s.toml"
    toml.write_text(f'name = "m"\nduration_h = 0.01\n[site]\nlatitude_deg = 30\nlongitude_deg = 110\n'
                    f'[physics]\nmodel = "{model}"\n')
    return toml


@pytest.mark.parametrize("change, words", [
    (('mass="50"', 'mass="-50"'), "body 'case' compiles to mass 0 kg"),       # before: ran to exit 0
    (('mass="50"', 'mass="0"'), "body 'case' compiles to mass 0 kg"),
    (('timestep="0.001"', 'timestep="0"'), 'timestep="0"'),
    (('timestep="0.001"', 'timestep="-0.001"'), 'timestep="-0.001"'),
    (('<option', '<option <'), "XML_ERROR_PARSING_ELEMENT"),           # before: cut to "XML parse error 6:"
    (('<site name="accel_y"', '<site name="accel_q"'), "no site named 'accel_y' (allowed: all three"),
    (('<site name="accel_z" pos', '<site name="accel_z" euler="0 0 0.1" pos'), "site 'accel_z' is rotated against site 'imu'"),
])
def test_an_mjcf_that_cannot_be_simulated_is_refused_before_the_physics(tmp_path, change, words):
    text = DEFAULT_MODEL.read_text()
    assert change[0] in text
    toml = _model_scenario(tmp_path, text.replace(change[0], change[1], 1))
    r = cli("run", toml, "--out", tmp_path / "r", "--quiet")
    assert r.returncode == 2 and words in r.stderr and str(tmp_path / "m.xml") in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and not (tmp_path / "r").exists()


def test_a_scenario_missing_keys_names_them_all_at_once(tmp_path):
    """Before: one missing key per attempt."""
    toml = tmp_path / "min.toml"
    toml.write_text('description = "x"\n')
    r = cli("run", toml, "--out", tmp_path / "r")
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1, r.stderr
    for key in ("name", "duration_h", "site.latitude_deg", "site.longitude_deg"):
        assert f"'{key}'" in r.stderr, r.stderr
    r = cli("run", toml, "--hours", 0.01, "--out", tmp_path / "r")                # --hours gives duration_h
    assert r.returncode == 2 and "'duration_h'" not in r.stderr and "'name'" in r.stderr, r.stderr
    assert not (tmp_path / "r").exists()


def test_duration_h_is_checked_when_hours_overrides_it(tmp_path):
    """Before: an invalid duration_h passed when --hours was given."""
    toml = tmp_path / "s.toml"
    toml.write_text('name = "x"\nduration_h = -3\n[site]\nlatitude_deg = 30\nlongitude_deg = 110\n')
    r = cli("run", toml, "--hours", 0.01, "--out", tmp_path / "r")
    assert r.returncode == 2 and "duration_h" in r.stderr and "out of range" in r.stderr, r.stderr
    assert not (tmp_path / "r").exists()


@pytest.fixture
def run_copy(run_dir, tmp_path):
    """A copy of the shared finished run directory, to break."""
    import shutil
    d = tmp_path / "run"
    shutil.copytree(run_dir, d)
    return d


def test_compare_checks_every_run_before_it_prints_or_creates(run_dir, run_copy, tmp_path):
    """A broken evaluation.h5 in the second run: before, the table was printed and an empty
    output directory left."""
    (run_copy / "evaluation.h5").write_bytes(b"not hdf5")
    r = cli("compare", run_dir, run_copy, "--out", tmp_path / "cmp")
    assert r.returncode == 2 and r.stdout == "" and "evaluation.h5" in r.stderr, (r.stdout, r.stderr)
    assert not (tmp_path / "cmp").exists()


def test_compare_refuses_a_string_for_a_number_in_one_line(run_copy, tmp_path):
    """Before: a traceback (the table's format of a string)."""
    p = run_copy / "summary.json"
    s = json.loads(p.read_text())
    scheme = next(iter(s["schemes"]))
    s["schemes"][scheme]["max_abs"]["pos_nmi"] = "0.5"
    p.write_text(json.dumps(s))
    r = cli("compare", run_copy, "--out", tmp_path / "cmp")
    assert r.returncode == 2 and r.stdout == "" and len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert f"schemes.{scheme}.max_abs.pos_nmi" in r.stderr and str(p) in r.stderr, r.stderr
    assert not (tmp_path / "cmp").exists()


@pytest.mark.parametrize("host, warned", [("0.0.0.0", True), ("192.168.1.5", True), ("127.0.0.1", False),
                                          ("localhost", False), ("::1", False)])
def test_the_viewer_warns_off_loopback(tmp_path, host, warned):
    """Bound as asked, with one warning line that the viewer has no authentication (read here
    before the source's refusal, so no server is started)."""
    r = cli("view", tmp_path / "none", "--host", host)
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1 + warned, r.stderr
    assert ("no authentication" in lines[0]) == warned, r.stderr


# -- calibration files -----------------------------------------------------------------------------

def _damaged(kind, tmp_path):
    """A calibration file of static-reversal's model, damaged as ``kind`` says (or of the dual-axis
    model: "dual-axis"), and the words its refusal says."""
    p = tmp_path / "cal.json"
    if kind == "dual-axis":
        write_calibration(p, scenario.load("static-reversal", changes=[DUAL_AXIS]))
        return p, "made on the model dual_axis (turntable axes z, x), this run's is swing_table (turntable axes z)"
    write_calibration(p, scenario.load("static-reversal"))
    text = p.read_text()
    if kind == "version":
        p.write_text(text.replace('"version": 1', '"version": 2'))
        return p, "calibration file version 2 is not one this rotsins reads (allowed: 1)"
    if kind == "edited":
        p.write_text(text.replace('"duration_s": 0.0', '"duration_s": 1.0'))
        return p, "checksum mismatch: the file was edited or damaged"
    p.write_text(text[:len(text) // 2])
    return p, "not valid JSON"


@pytest.mark.parametrize("command", ["run", "sweep", "monte-carlo-nav"])
@pytest.mark.parametrize("kind", ["dual-axis", "version", "edited", "truncated"])
def test_a_bad_calibration_file_is_refused_before_anything(tmp_path, command, kind):
    """Another model's file, one of an unknown version, an edited or a truncated one: one line
    naming the file, exit 2, no output."""
    cal, words = _damaged(kind, tmp_path)
    out = tmp_path / "out"
    r = cli(*_command(command, out), "--hours", 0.001, "--alignment-hours", 0, "--calibration", cal)
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2 and len(lines) == 1 and lines[0].startswith(f"rotsins: error: {cal}: "), r.stderr
    assert words in lines[0] and not out.exists(), r.stderr


def test_a_calibration_applies_to_navigation_only(tmp_path):
    """A single dataset records the IMU's output, not a navigation: --calibration there is a
    mistake, said before anything."""
    cal = tmp_path / "cal.json"
    write_calibration(cal, scenario.load("static-reversal"))
    r = cli(*_command("dataset", tmp_path / "d.h5"), "--hours", 0.001, "--calibration", cal)
    assert r.returncode == 2 and "--calibration applies to a batch with --nav" in r.stderr, r.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["cal.json"]


def test_a_route_over_the_pole_is_refused_before_anything(tmp_path):
    """A route leaving the model's validity is refused in one line naming the leg, exit 2, nothing
    written (the route is planned when the scenario is read)."""
    toml = tmp_path / "s.toml"
    toml.write_text('name = "x"\nduration_h = 1.0\n[site]\nlatitude_deg = 30\nlongitude_deg = 110\n'
                    '[route]\nlegs = [{ speed_kn = 15.0, waypoint = { latitude_deg = 60.0, longitude_deg = -70.0 } }]\n')
    r = cli("run", toml, "--out", tmp_path / "r")
    assert r.returncode == 2 and "'route.legs[0].waypoint'" in r.stderr and "a pole cannot be crossed" in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1 and not (tmp_path / "r").exists()
