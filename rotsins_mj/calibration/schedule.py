"""The calibration schedules: a turntable schedule per model (schedules/<model>.toml, a partial
scenario of its [turntable] table) and the scenario a calibration runs: the user's scenario (its
model, site, sensors, unit) with the schedule's turntable, the swing table held still (or, asked,
swinging as the scenario says: the filter measures the table's centre, which stays still either
way), no self-alignment, for one cycle of the schedule (at most MAX_S).
"""

import tomllib
from pathlib import Path

from ..refusal import UserError

SCHEDULES_DIR = Path(__file__).resolve().parent / "schedules"
MAX_S = 7200.0                         # a calibration's length at most, s
COARSE_S = 240.0                       # the coarse alignment at rest before the filter starts, s


def default_schedule(scenario):
    """The built-in schedule file of the scenario's model (its MJCF file's stem), or a refusal."""
    p = SCHEDULES_DIR / f"{scenario.model_path.stem}.toml"
    if not p.is_file():
        known = ", ".join(sorted(q.stem for q in SCHEDULES_DIR.glob("*.toml")))
        raise UserError(f"{scenario.source}: physics.model = {scenario.model_path.stem!r} has no built-in "
                        f"calibration schedule (built-in: {known}); give one with --schedule FILE")
    return p


def _table(path):
    """The schedule file's [turntable] table, or a one-line refusal."""
    try:
        table = tomllib.loads(Path(path).read_text())
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise UserError(f"{path}: not valid TOML: {exc}") from None
    except OSError as exc:
        raise UserError(f"{path}: cannot read ({exc.strerror})") from None
    extra = sorted(set(table) - {"turntable"})
    if extra:
        raise UserError(f"{path}: {extra[0]}: unknown table (a calibration schedule holds [turntable] only)")
    if table.get("turntable", {}).get("schedule") != "steps":
        raise UserError(f"{path}: turntable.schedule must be 'steps' (a calibration schedule's turns)")
    return table["turntable"]


def calibration_scenario(scenario, schedule=None, swing=False):
    """The scenario of a calibration (module docstring) with the schedule file ``schedule`` (None:
    the model's built-in one), the swing table still unless ``swing``: validated again, so a step
    about an axis the model lacks is refused in one line naming the file; a cycle longer than
    MAX_S, or without COARSE_S of rest before its first turn, is refused too."""
    path = Path(schedule) if schedule is not None else default_schedule(scenario)
    tt = _table(path)
    changes = {"turntable": tt} if swing else {"turntable": tt, "swing": {a: [] for a in ("azimuth", "pitch", "roll")}}
    sc = scenario.updated(changes, source=str(path))
    cycle = sc.turntable.cycle
    if cycle > MAX_S:
        raise UserError(f"{path}: turntable.steps: one cycle lasts {cycle:.0f} s: allowed at most {MAX_S:.0f} s")
    first = sc.turntable.steps[0].before
    if first < COARSE_S:
        raise UserError(f"{path}: turntable.steps[0].dwell_before_s = {first:g}: allowed [{COARSE_S:g}, 86400] "
                        "(the coarse alignment's rest)")
    return sc.aligned().updated({"duration_h": cycle / 3600.0}, source=str(path)), path
