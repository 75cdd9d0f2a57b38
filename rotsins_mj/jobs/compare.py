"""``rotsins compare``: finished runs side by side, as a table and as figures."""

from pathlib import Path

from ..io.atomic import refused, write_text_atomic
from ..io.run_dir import RunDir
from ..refusal import UserError
from . import report


def compare(run_dirs, out):
    """Print the runs' maximum errors side by side and write compare.md and compare_*.png into
    ``out``. Every run is read and checked before anything is printed or created; a refusal
    leaves no directory behind."""
    out = Path(out)
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise UserError(f"{out}: already exists and is not an empty directory; choose another --out")
    runs = [RunDir(d) for d in run_dirs]
    summaries = [r.summary() for r in runs]
    for r, s in zip(runs, summaries):
        check_summary(r.path / "summary.json", s)
    labels = [Path(d).name for d in run_dirs]
    series = {}
    for r, lab in zip(runs, labels):
        for name, (s, _) in r.evaluation()[0].items():
            series[f"{lab}: {name}"] = s
    text = report.table(summaries, labels=labels)
    created = not out.exists()
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise refused(out, exc) from None
    figs = []
    try:
        for name, cols in (("attitude", (1, 0, 2)), ("velocity", (3, 4)), ("position", (5, 6, 7))):
            report.error_figure(out / f"compare_{name}.png", f"Vehicle {name} errors", series, None, cols)
            figs.append(f"compare_{name}.png")
        md = ["# Runs compared: maximum absolute errors", "", text, "",
              *(f"- {lab}: {s['scenario']}, {s['hours']:g} h, seed {s['seed']}" for lab, s in zip(labels, summaries)),
              "", *(f"![{f}]({f})" for f in figs), ""]
        write_text_atomic(out / "compare.md", "\n".join(md))
    except BaseException:
        for f in figs:
            (out / f).unlink(missing_ok=True)
        if created:
            out.rmdir()
        raise
    print(text)
    return out


def check_summary(path, summ):
    """Refuse, in one line naming ``path`` and the key, a summary.json whose values the comparison
    reads are not of their type in rotsins_mj/io/summary.schema.json: scenario a string, hours a
    number, seed an integer, and per scheme a max_abs table of numbers or null."""
    def want(ok, key, what, value):
        if not ok:
            raise UserError(f"{path}: key '{key}' must be {what}, got {value!r}")

    number = lambda v: isinstance(v, (int, float)) and not isinstance(v, bool)
    want(isinstance(summ, dict), "(root)", "an object", summ)
    for key, ok, what in (("scenario", lambda v: isinstance(v, str), "a string"),
                          ("hours", number, "a number"),
                          ("seed", lambda v: isinstance(v, int) and not isinstance(v, bool), "an integer"),
                          ("schemes", lambda v: isinstance(v, dict) and v, "an object with an entry per scheme")):
        want(key in summ and ok(summ[key]), key, what, summ.get(key, "nothing"))
    for name, res in summ["schemes"].items():
        t = res.get("max_abs") if isinstance(res, dict) else None
        want(isinstance(t, dict), f"schemes.{name}.max_abs", "an object", t)
        for f, *_ in report.FIELDS:
            want(f in t and (t[f] is None or number(t[f])), f"schemes.{name}.max_abs.{f}", "a number or null",
                 t.get(f, "nothing"))
