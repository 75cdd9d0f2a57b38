"""``rotsins compare``: finished runs side by side, as a table and as figures."""

import json
from pathlib import Path

from . import report
from .evaluate import read_evaluation
from .userror import UserError


def load_summary(run_dir):
    """A finished run directory's summary; one-line errors for anything else."""
    d = Path(run_dir)
    if not d.is_dir():
        raise UserError(f"{d}: not a run directory")
    if (d / "INCOMPLETE").exists():
        raise UserError(f"{d}: the run is incomplete ({(d / 'INCOMPLETE').read_text().strip()})")
    try:
        return json.loads((d / "summary.json").read_text())
    except FileNotFoundError:
        raise UserError(f"{d}: no summary.json, not a finished run directory") from None
    except json.JSONDecodeError as exc:
        raise UserError(f"{d / 'summary.json'}: not valid JSON ({exc.msg}, line {exc.lineno})") from None


def compare(run_dirs, out):
    """Print the runs' maximum errors side by side and write compare.md and compare_*.png into ``out``."""
    summaries = [load_summary(d) for d in run_dirs]
    labels = [Path(d).name for d in run_dirs]
    text = report.table(summaries, labels=labels)
    print(text)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    series = {}
    for d, lab in zip(run_dirs, labels):
        for name, (s, _) in read_evaluation(Path(d) / "evaluation.h5")[0].items():
            series[f"{lab}: {name}"] = s
    figs = []
    for name, cols in (("attitude", (1, 0, 2)), ("velocity", (3, 4)), ("position", (5, 6, 7))):
        report.error_figure(out / f"compare_{name}.png", f"Vehicle {name} errors", series, None, cols)
        figs.append(f"compare_{name}.png")
    md = ["# Runs compared: maximum absolute errors", "", text, "",
          *(f"- {lab}: {s['scenario']}, {s['hours']:g} h, seed {s['seed']}" for lab, s in zip(labels, summaries)),
          "", *(f"![{f}]({f})" for f in figs), ""]
    (out / "compare.md").write_text("\n".join(md))
    return out
