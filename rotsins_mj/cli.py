"""The ``rotsins`` command line: thin over the pipeline; user mistakes are one line and exit 2."""

import argparse
import contextlib
import gc
import os
import sys
import time

from .refusal import UserError, reason


_COMPRESS = "store the dataset with gzip (about 40 %% smaller, several times slower to write)"


def _cmd_scenarios(args):
    from . import scenario
    names = scenario.builtin_names()
    width = max(map(len, names))            # every description starts in one column
    for name in names:
        print(f"{name:{width}s}  {scenario.load(name).description}")


def _load(args):
    """The scenario of a command: its name or file, --hours, --schemes (nav.schemes) and
    --unit-seed (unit.seed)."""
    from . import scenario
    sc = scenario.load(args.scenario, hours=args.hours, alignment_hours=args.alignment_hours)
    if getattr(args, "schemes", None) is not None:
        names = [n.strip() for n in args.schemes.split(",") if n.strip()]
        sc = sc.updated({"nav": {"schemes": names}}, source=f"--schemes {args.schemes}")
    if getattr(args, "unit_seed", None) is not None:
        sc = sc.updated({"unit": {"seed": args.unit_seed}}, source=f"{sc.source} with --unit-seed {args.unit_seed}")
    return sc


def _calibration(args, sc):
    """The Calibration of --calibration FILE (None without one), read and checked against the
    scenario's model and unit before anything is written: a file of another model or axis set is
    refused, one of another unit said in one line (io.calibration_file)."""
    if args.calibration is None:
        return None
    from .io.calibration_file import check, read
    from .sim.model import load_rig
    cal = read(args.calibration)
    note = check(cal, load_rig(sc.model_path), sc.unit)
    if note is not None:
        print(f"rotsins: note: {note}", file=sys.stderr, flush=True)
    return cal


def _cmd_dataset(args):
    from .io.dataset_writer import DatasetWriter, check_writable
    from .pipeline import Pipeline, feed, error_models, ideal_chunks

    if args.monte_carlo is None:
        for flag in ("nav", "vary_physics", "workers"):
            if getattr(args, flag):
                raise UserError(f"--{flag.replace('_', '-')} applies to a batch only: add --monte-carlo N")
    for flag in ("schemes", "calibration"):
        if getattr(args, flag) is not None and not args.nav:
            raise UserError(f"--{flag} applies to a batch with --nav (a single dataset records no navigation)")
    sc = _load(args)
    if args.monte_carlo is not None:
        return _monte_carlo(sc, args, _calibration(args, sc))
    check_writable(args.out)
    models = error_models(sc, args.seed, "all" if args.ideal else args.off)
    t0 = time.perf_counter()
    with _cluster(args) as cluster, DatasetWriter(args.out, sc, args.seed, models, compress=args.compress) as w:
        feed(ideal_chunks(sc, models, progress=not args.quiet, cluster=cluster), Pipeline([w], models.sensors))
    wall = time.perf_counter() - t0
    print(f"wrote {args.out}: {sc.name}, {sc.duration / 3600:g} h, {sc.n_epochs + 1} epochs at "
          f"{sc.imu_rate} Hz, {wall:.1f} s wall ({sc.duration / wall:.0f}x real time)")


def _cmd_run(args):
    from .jobs import report
    from .jobs.run import default_dir, run

    if args.compress and not args.dataset:
        raise UserError("--compress applies to the full-rate dataset: add --dataset")
    if args.scheduler and (args.threads or args.physics_workers):
        raise UserError("--threads and --scheduler: give one (the physics on threads here, or on a Dask cluster)")
    threads = _physics_threads(args)
    sc = _load(args)
    cal = _calibration(args, sc)
    out = args.out = args.out or default_dir(sc.name)
    with _cluster(args) as cluster:
        summ = run(sc, out, seed=args.seed, ideal=args.ideal, progress=not args.quiet, threads=threads,
                   dataset=args.dataset, compress=args.compress, off=args.off, calibration=cal, cluster=cluster)
    print(report.table([summ]))
    print(f"wrote {out}: summary.json, report.md, figures, playback.h5{', run.h5' if args.dataset else ''} "
          f"({summ['wall_s']:.0f} s wall, {summ['speed_x_real_time']:.0f}x real time)")
    return 0


def _cluster(args):
    """The Dask cluster of --scheduler (jobs.cluster.Cluster, connected on entering: an
    unreachable scheduler refused before anything is written), or nothing to enter without one."""
    if not args.scheduler:
        return contextlib.nullcontext()
    from .jobs.cluster import Cluster
    return Cluster(args.scheduler)


def _cmd_compare(args):
    from datetime import datetime

    from .jobs.compare import compare
    out = compare(args.runs, args.out or f"runs/compare-{datetime.now():%Y%m%d-%H%M%S}")
    print(f"wrote {out}: compare.md and figures")


def _cmd_sweep(args):
    from datetime import datetime

    from .jobs.sweep import parse_param, sweep

    sc = _load(args)
    cal = _calibration(args, sc)
    params = [parse_param(p) for p in args.param]
    out = args.out = args.out or f"runs/sweep-{sc.name}-{datetime.now():%Y%m%d-%H%M%S}"
    sweep(sc, params, out, seed=args.seed, jobs=args.jobs, calibration=cal)
    print(f"wrote {out}: sweep.md, sweep.json, a sweep-KEY.png per key and one run directory per value")


def _loopback(host):
    """Whether ``host`` names this machine's loopback only (127.0.0.0/8, ::1, localhost)."""
    import ipaddress
    if host.lower() == "localhost":
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def _cmd_calibrate(args):
    from . import scenario
    from .jobs.calibrate import calibrate, report_dir

    sc = scenario.load(args.scenario)
    run = calibrate(sc, args.out, seed=args.seed, unit_seed=args.unit_seed, schedule=args.schedule, swing=args.swing,
                    overwrite=args.overwrite, threads=_physics_threads(args), progress=not args.quiet)
    s = run.summary
    print(f"wrote {args.out} and {report_dir(args.out)}/: {s['scenario']} on its schedule "
          f"({s['duration_s'] / 60:.1f} min), unit seed {s['unit_seed']}; unobservable: "
          f"{', '.join(s['unobservable']) or 'none'}")


def _cmd_view(args):
    if not _loopback(args.host):
        print(f"rotsins: warning: --host {args.host}: the viewer has no authentication; anyone who can reach "
              f"this address can watch and control it", file=sys.stderr, flush=True)
    if not args.live:                    # bad input fails before viser and MuJoCo are imported
        from .viewer.recording import open_recording
        open_recording(args.source)
    from .viewer.app import serve
    serve(args.source, host=args.host, port=args.port, live=args.live, hours=args.hours,
          alignment_hours=args.alignment_hours, seed=args.seed, out=lambda line: print(line, flush=True))


def _cmd_render(args):
    from .viewer.video import render
    render(args.source, args.out, seconds=args.seconds, fps=args.fps, start=args.start,
           size=(args.width, args.height), progress=not args.quiet)


def _port(text):
    try:
        p = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--port takes an integer, got {text!r}") from None
    if not 1 <= p <= 65535:
        raise argparse.ArgumentTypeError(f"--port = {text}: allowed 1 to 65535")
    return p


def _bounded(name, lo, hi, kind=float):
    """An argparse type: a number of ``kind`` in [lo, hi], with a one-line error naming --name."""
    def parse(text):
        try:
            v = kind(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"--{name} takes a number, got {text!r}") from None
        if not lo <= v <= hi:
            raise argparse.ArgumentTypeError(f"--{name} = {text}: allowed {lo} to {hi}")
        return v
    return parse


def _seed_of(flag):
    """An argparse type: a seed, an integer in [0, 2**63), with a one-line error naming --flag."""
    def parse(text):
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"--{flag} takes an integer, got {text!r}") from None
        if not 0 <= v < 2**63:
            raise argparse.ArgumentTypeError(f"--{flag} = {text}: allowed 0 to 2**63 - 1 ({2**63 - 1})")
        return v
    return parse


#: --seed: what every random draw and the files' seed attribute hold.
_seed = _seed_of("seed")


def _monte_carlo(sc, args, calibration=None):
    from .sensors.error_models import TERMS
    from .jobs.montecarlo import run_batch

    if args.scheduler and args.workers:
        raise UserError("--scheduler and --workers: give one (a cluster's address, or a local Dask cluster's size)")
    t0 = time.perf_counter()
    run_batch(sc, args.out, args.monte_carlo, base_seed=args.seed, off=list(TERMS) if args.ideal else args.off,
              nav=args.nav, vary_physics=args.vary_physics, scheduler=args.scheduler, dask_workers=args.workers,
              calibration=calibration, report=lambda line: print(line, flush=True))
    print(f"wrote {args.out}: {args.monte_carlo} members of {sc.name}, {sc.duration / 3600:g} h, index.json"
          f"{', summary.md/.json/.png' if args.nav else ''} ({time.perf_counter() - t0:.1f} s wall)")


def _cmd_export(args):
    from .io.export import export
    files = export(args.file, args.format, args.out)
    print(f"wrote {args.out}: {', '.join(f.name for f in files)}")


def _export_format(text):
    """--format: a name of io.export.FORMATS (imported only when the export command parses)."""
    from .io.export import FORMATS
    if text not in FORMATS:
        raise argparse.ArgumentTypeError(f"--format {text}: not an export format (allowed: {', '.join(FORMATS)})")
    return text


class _ExportHelp(argparse.HelpFormatter):
    """``rotsins export --help``: the --format line from io.export.FORMATS, each format's name and
    help, imported only when the help is shown."""

    def _expand_help(self, action):
        if action.dest != "format":
            return super()._expand_help(action)
        from .io.export import FORMATS
        return "; ".join(f"{name}: {f.help}" for name, f in FORMATS.items()) + " (docs/export.md)"


def _positive_hours(text):
    """--hours, checked against the scenario schema's own range for duration_h."""
    from .scenario import SCHEMA
    spec = SCHEMA["duration_h"]
    try:
        h = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"--hours takes a number of hours, got {text!r}") from None
    if not spec.lo < h <= spec.hi:
        raise argparse.ArgumentTypeError(f"--hours = {text}: allowed {spec.allowed()}")
    return h


def _alignment_hours(text):
    """--alignment-hours: 0 (no self-alignment) or within the schema's range for alignment.duration_h."""
    from .scenario import SCHEMA
    spec = SCHEMA["alignment"].schema["duration_h"]
    try:
        h = float(text)
    except ValueError:
        h = -1.0
    if not (h == 0.0 or spec.lo < h <= spec.hi):
        raise argparse.ArgumentTypeError(f"--alignment-hours = {text}: allowed 0 (none) or {spec.allowed()}")
    return h


_ALIGNMENT_HELP = ("override the self-alignment's time before the navigation (alignment.duration_h); 0: none, "
                   "the navigation starts from the truth with the scenario's [nav] initial errors")


def _threads(flag):
    """An argparse type: a number of physics threads, 1 .. 4 x the cores, a one-line error naming --flag."""
    def parse(text):
        try:
            n = int(text)
        except ValueError:
            n = 0
        if not 1 <= n <= 4 * (os.cpu_count() or 1):
            raise argparse.ArgumentTypeError(f"--{flag} = {text}: allowed 1 .. {4 * (os.cpu_count() or 1)}")
        return n
    return parse


def _physics_threads(args):
    """The physics threads of a command: --threads, or its old name --workers (with a one-line
    note); default the cores available (sim.parallel.default_threads). The output's bytes do not
    depend on it (tests/test_parallel.py)."""
    from .sim.parallel import default_threads
    if args.physics_workers is not None:
        if args.threads is not None:
            raise UserError("--workers is the old name of --threads: give one of them")
        print("rotsins: note: --workers is renamed --threads (the physics threads; the old name is read until "
              "the next version)", file=sys.stderr)
        return args.physics_workers
    return args.threads if args.threads is not None else default_threads()


def _error_term(text):
    from .sensors.error_models import TERMS
    if text not in TERMS:
        raise argparse.ArgumentTypeError(f"--off {text}: not an error term (allowed: {', '.join(TERMS)})")
    return text


_SCHEMES_HELP = ("the navigation schemes to run, registered names comma-separated (default every one; the "
                 "scenario key nav.schemes)")
_CALIBRATION_HELP = ("a calibration file (rotsins calibrate; docs/calibration-format.md): its compensation replaces "
                     "the nominal one before every scheme and the self-alignment; a file of another model is refused")
_SCHEDULER_HELP = ("the physics' segments as tasks on a Dask cluster instead of threads here: tcp://HOST:PORT "
                   "(a running scheduler) or local:N (N worker processes started and stopped by the command); "
                   "the same bytes as on threads")
_UNIT_SEED_HELP = "the IMU unit's manufacturing seed, overriding the scenario key unit.seed"


def _unit_options(s, calibration_where=""):
    """--unit-seed and --calibration on a command's parser ``s`` (``calibration_where``: where
    the latter applies, e.g. "batch with --nav: ")."""
    s.add_argument("--unit-seed", type=_seed_of("unit-seed"), metavar="N", help=_UNIT_SEED_HELP)
    s.add_argument("--calibration", metavar="FILE", help=calibration_where + _CALIBRATION_HELP)


def build_parser():
    p = argparse.ArgumentParser(prog="rotsins", description="Rotation-modulated RLG SINS simulated with MuJoCo.")
    sub = p.add_subparsers(dest="command", required=True)
    s = sub.add_parser("scenarios", help="list the built-in scenarios")
    s.set_defaults(func=_cmd_scenarios)
    s = sub.add_parser("dataset", help="simulate a scenario and write its truth and ideal IMU data to HDF5")
    s.add_argument("scenario", help="built-in scenario name or TOML file")
    s.add_argument("--hours", type=_positive_hours, help="override the scenario's navigation time (duration_h; a self-alignment comes before it)")
    s.add_argument("--alignment-hours", type=_alignment_hours, metavar="H", help=_ALIGNMENT_HELP)
    s.add_argument("--out", required=True,
                   help="output HDF5 file (written as FILE.part, renamed when complete); with --monte-carlo a directory")
    s.add_argument("--seed", type=_seed, default=0, help="seed of every random draw (recorded in the file)")
    s.add_argument("--ideal", action="store_true", help="switch every error term off")
    s.add_argument("--off", action="append", default=[], type=_error_term, metavar="TERM",
                   help="switch one error term off (repeatable), e.g. gyro.arw, encoder.harmonics")
    s.add_argument("--quiet", action="store_true", help="no progress bar")
    s.add_argument("--compress", action="store_true", help=_COMPRESS)
    s.add_argument("--monte-carlo", type=_bounded("monte-carlo", 1, 100000, int), metavar="N",
                   help="a batch of N datasets sharing one truth, each with its own errors; --out is then a directory")
    s.add_argument("--nav", action="store_true", help="batch: every scheme's navigation in every member, and a summary")
    s.add_argument("--schemes", metavar="NAME,...", help=_SCHEMES_HELP)
    s.add_argument("--vary-physics", action="store_true",
                   help="batch: run the physics per member (turntable rate instability drawn per member)")
    s.add_argument("--scheduler", metavar="ADDRESS", help=_SCHEDULER_HELP + "; with --monte-carlo its members")
    s.add_argument("--workers", type=_bounded("workers", 1, 1024, int), metavar="N",
                   help="batch: run the members on a local Dask cluster of N worker processes")
    _unit_options(s, "batch with --nav: ")
    s.set_defaults(func=_cmd_dataset)
    s = sub.add_parser("run", help="the main job: physics, errors, every navigation scheme, report")
    s.add_argument("scenario", nargs="?", default="swing-four-position",
                   help="built-in scenario name or TOML file (default swing-four-position, its full 24 h)")
    s.add_argument("--hours", type=_positive_hours, help="override the scenario's navigation time (duration_h; a self-alignment comes before it)")
    s.add_argument("--alignment-hours", type=_alignment_hours, metavar="H", help=_ALIGNMENT_HELP)
    s.add_argument("--seed", type=_seed, default=0, help="seed of every random draw")
    s.add_argument("--out", help="run directory (default runs/<scenario>-<timestamp>)")
    s.add_argument("--ideal", action="store_true", help="switch every error term off")
    s.add_argument("--off", action="append", default=[], type=_error_term, metavar="TERM",
                   help="switch one error term off (repeatable), e.g. gyro.arw, encoder.harmonics")
    s.add_argument("--dataset", action="store_true",
                   help="also write the full-rate dataset run.h5 (every epoch: about 0.45 GB per simulated hour)")
    s.add_argument("--threads", type=_threads("threads"), metavar="N",
                   help="physics threads, the run simulated parallel in time (default the cores available; "
                        "the outputs are the same bytes for every N, wall time aside)")
    s.add_argument("--workers", type=_threads("workers"), dest="physics_workers", help=argparse.SUPPRESS)
    s.add_argument("--scheduler", metavar="ADDRESS", help=_SCHEDULER_HELP)
    s.add_argument("--quiet", action="store_true", help="no progress bar")
    s.add_argument("--compress", action="store_true", help="with --dataset: " + _COMPRESS)
    s.add_argument("--schemes", metavar="NAME,...", help=_SCHEMES_HELP)
    _unit_options(s)
    s.set_defaults(func=_cmd_run)
    s = sub.add_parser("compare", help="finished runs side by side: table and figures")
    s.add_argument("runs", nargs="+", help="run directories")
    s.add_argument("--out", help="output directory (default runs/compare-<timestamp>)")
    s.set_defaults(func=_cmd_compare)
    s = sub.add_parser("sweep", help="runs over the values of scenario keys, each key alone, in parallel")
    s.add_argument("scenario", help="built-in scenario name or TOML file")
    s.add_argument("--param", required=True, action="append", metavar="KEY=V1,V2,...",
                   help="dotted scenario key and values, e.g. errors.encoder.harmonics.0.amplitude_arcsec=10,60,600; "
                        "repeat for more keys, each swept alone")
    s.add_argument("--hours", type=_positive_hours, help="override the scenario's navigation time (duration_h; a self-alignment comes before it)")
    s.add_argument("--alignment-hours", type=_alignment_hours, metavar="H", help=_ALIGNMENT_HELP)
    s.add_argument("--seed", type=_seed, default=0, help="seed of every run")
    s.add_argument("--jobs", type=_bounded("jobs", 1, 256, int),
                   help="parallel runs of a key that enters the physics (default: the number of cores)")
    s.add_argument("--out", help="output directory (default runs/sweep-<scenario>-<timestamp>)")
    s.add_argument("--schemes", metavar="NAME,...", help=_SCHEMES_HELP)
    _unit_options(s)
    s.set_defaults(func=_cmd_sweep)
    s = sub.add_parser("calibrate", help="the system-level calibration on the turntable: its schedule, the filter, "
                                         "the calibration file and its report")
    s.add_argument("scenario", help="built-in scenario name or TOML file: its model, site, sensors and [unit]")
    s.add_argument("--out", required=True, help="the calibration file to write (JSON; the report goes to "
                                                "FILE's stem + '-report/' beside it)")
    s.add_argument("--unit-seed", type=_seed, metavar="N", help="the unit's manufacturing draw (overrides unit.seed)")
    s.add_argument("--seed", type=_seed, default=0, help="seed of the run's noise draws")
    s.add_argument("--schedule", metavar="FILE", help="a calibration schedule TOML (default the model's built-in one, "
                                                      "rotsins_mj/calibration/schedules/)")
    s.add_argument("--swing", action="store_true", help="the swing table swings as the scenario says (default held "
                                                        "still); the filter measures its still centre either way")
    s.add_argument("--overwrite", action="store_true", help="replace an existing calibration file and report")
    s.add_argument("--threads", type=_threads("threads"), metavar="N",
                   help="physics threads (default the cores available; the output does not depend on it)")
    s.set_defaults(physics_workers=None)
    s.add_argument("--quiet", action="store_true", help="no progress bar")
    s.set_defaults(func=_cmd_calibrate)
    s = sub.add_parser("view", help="show a run in the browser (viser): model, playback, charts")
    s.add_argument("source", help="run directory or dataset file; with --live, a scenario name or TOML file")
    s.add_argument("--port", type=_port, help="port to serve on (default: a free one; an error if taken)")
    s.add_argument("--host", default="127.0.0.1", help="address to serve on (default 127.0.0.1)")
    s.add_argument("--live", action="store_true", help="simulate and navigate the scenario while showing it")
    s.add_argument("--hours", type=_positive_hours, help="with --live: override the scenario's navigation time (duration_h)")
    s.add_argument("--alignment-hours", type=_alignment_hours, metavar="H", help="with --live: " + _ALIGNMENT_HELP)
    s.add_argument("--seed", type=_seed, default=0, help="with --live: seed of every random draw")
    s.set_defaults(func=_cmd_view)
    s = sub.add_parser("render", help="render a run or scenario to MP4 or GIF with MuJoCo's offscreen renderer")
    s.add_argument("source", help="run directory, dataset file, or scenario name / TOML file (simulated)")
    s.add_argument("--out", required=True, help="output video, FILE.mp4 or FILE.gif")
    s.add_argument("--seconds", type=_bounded("seconds", 0.1, 86400.0), default=10.0,
                   help="length of the window rendered, s of simulated time (default 10)")
    s.add_argument("--start", type=_bounded("start", 0.0, 864000.0), default=0.0,
                   help="start of the window, s (default 0)")
    s.add_argument("--fps", type=_bounded("fps", 1, 120, int), default=25, help="frames per second (default 25)")
    s.add_argument("--width", type=_bounded("width", 16, 3840, int), default=1280, help="frame width, px (default 1280)")
    s.add_argument("--height", type=_bounded("height", 16, 2160, int), default=720, help="frame height, px (default 720)")
    s.add_argument("--quiet", action="store_true", help="no progress bar")
    s.set_defaults(func=_cmd_render)
    s = sub.add_parser("export", help="export a dataset for other tools (--format)", formatter_class=_ExportHelp)
    s.add_argument("file", help="dataset file (FILE.h5, see docs/dataset-format.md)")
    s.add_argument("--format", required=True, type=_export_format, metavar="FORMAT",
                   help="the formats of rotsins_mj.io.export.FORMATS")
    s.add_argument("--out", required=True, help="output directory")
    s.set_defaults(func=_cmd_export)
    return p


def main(argv=None):
    args = build_parser().parse_args(argv)
    try:
        code = args.func(args) or 0
    except UserError as exc:
        print(f"rotsins: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:                  # the machine refused an output (full disk, read-only, quota)
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"rotsins: error: {where}cannot write ({reason(exc)})", file=sys.stderr)
        return 2
    except KeyboardInterrupt as exc:        # Ctrl-C, or another signal (jobs.interrupt)
        from .jobs.interrupt import exit_status, signal_name
        print(f"rotsins: {args.command} stopped by {signal_name(exc)}; {_left_behind(args)}", file=sys.stderr)
        return exit_status(exc)
    return code


def _left_behind(args):
    """What an interrupted command leaves, in a few words."""
    out = getattr(args, "out", None)
    if args.command == "dataset" and args.monte_carlo is None:
        return f"{out} not written (its partial {out}.part removed)"
    if args.command in ("scenarios", "view") or out is None or not os.path.exists(out):
        return "nothing written"
    if args.command == "run":
        return f"the partial outputs in {out} are marked incomplete (INCOMPLETE, *.h5.part), no summary written"
    if args.command == "sweep":
        return f"the runs in {out} that did not finish are marked incomplete (INCOMPLETE), no sweep.json written"
    if args.command == "dataset":
        return f"the members finished are in {out} (index.json); the same command makes the rest"
    return f"the outputs in {out} are incomplete (the file being written was removed)"


def _abandoned_output():
    """Whether an output failed even to close (its HDF5 objects must not be torn down)."""
    streamed = sys.modules.get("rotsins_mj.io.streamed_h5")
    return streamed is not None and streamed.abandoned()


def entry():
    """The console script: main() with SIGINT, SIGTERM and SIGHUP stopping it as Ctrl-C does
    (jobs.interrupt), and after a stop, whose outputs are closed and marked by then, an immediate
    exit (the interpreter's teardown of numba and MuJoCo would take seconds); likewise after an
    output that failed to close (StreamedH5: its partial file is removed)."""
    from .jobs.interrupt import stop_on_signals
    stop_on_signals()
    code = main()
    if code > 128 or (code == 2 and _abandoned_output()):
        gc.collect()                    # a stopped pool's queues: their semaphores leave the resource tracker
        sys.stdout.flush()
        sys.stderr.flush()
        os._exit(code)
    sys.exit(code)


if __name__ == "__main__":
    entry()
