"""The ``rotsins`` command line: thin over the pipeline; user mistakes are one line and exit 2."""

import argparse
import sys
import time

from .userror import UserError


def _cmd_scenarios(args):
    from . import scenario
    for name in scenario.builtin_names():
        s = scenario.load(name)
        print(f"{name:22s} {s.description}")


def _cmd_dataset(args):
    from . import scenario
    from .dataset import DatasetWriter, check_writable
    from .pipeline import error_models, measured_stream

    sc = scenario.load(args.scenario, hours=args.hours)
    check_writable(args.out)
    models = error_models(sc, args.seed, "all" if args.ideal else args.off)
    t0 = time.perf_counter()
    with DatasetWriter(args.out, sc, args.seed, models) as w:
        for chunk in measured_stream(sc, models, progress=not args.quiet):
            w.write(chunk)
    wall = time.perf_counter() - t0
    print(f"wrote {args.out}: {sc.name}, {sc.duration / 3600:g} h, {sc.n_epochs + 1} epochs at "
          f"{sc.imu_rate} Hz, {wall:.1f} s wall ({sc.duration / wall:.0f}x real time)")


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


def _error_term(text):
    from .errors import TERMS
    if text not in TERMS:
        raise argparse.ArgumentTypeError(f"--off {text}: not an error term (allowed: {', '.join(TERMS)})")
    return text


def build_parser():
    p = argparse.ArgumentParser(prog="rotsins", description="Rotation-modulated RLG SINS simulated with MuJoCo.")
    sub = p.add_subparsers(dest="command", required=True)
    s = sub.add_parser("scenarios", help="list the built-in scenarios")
    s.set_defaults(func=_cmd_scenarios)
    s = sub.add_parser("dataset", help="simulate a scenario and write its truth and ideal IMU data to HDF5")
    s.add_argument("scenario", help="built-in scenario name or TOML file")
    s.add_argument("--hours", type=_positive_hours, help="override the scenario's duration")
    s.add_argument("--out", required=True, help="output HDF5 file (written as FILE.part, renamed when complete)")
    s.add_argument("--seed", type=int, default=0, help="seed of every random draw (recorded in the file)")
    s.add_argument("--ideal", action="store_true", help="switch every error term off")
    s.add_argument("--off", action="append", default=[], type=_error_term, metavar="TERM",
                   help="switch one error term off (repeatable), e.g. gyro.arw, encoder.harmonics")
    s.add_argument("--quiet", action="store_true", help="no progress bar")
    s.set_defaults(func=_cmd_dataset)
    return p


def main(argv=None):
    args = build_parser().parse_args(argv)
    try:
        args.func(args)
    except UserError as exc:
        print(f"rotsins: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("rotsins: interrupted", file=sys.stderr)
        return 130
    return 0


if __name__ == "__main__":
    sys.exit(main())
