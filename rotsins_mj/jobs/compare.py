"""``rotsins compare``: finished runs side by side, as a table and as figures."""

from pathlib import Path

from ..io.atomic import write_text_atomic
from ..io.run_dir import RunDir
from . import report


def compare(run_dirs, out):
    """Print the runs' maximum errors side by side and write compare.md and compare_*.png into ``out``."""
    runs = [RunDir(d) for d in run_dirs]
    summaries = [r.summary() for r in runs]
    labels = [Path(d).name for d in run_dirs]
    text = report.table(summaries, labels=labels)
    print(text)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    series = {}
    for r, lab in zip(runs, labels):
        for name, (s, _) in r.evaluation()[0].items():
            series[f"{lab}: {name}"] = s
    figs = []
    for name, cols in (("attitude", (1, 0, 2)), ("velocity", (3, 4)), ("position", (5, 6, 7))):
        report.error_figure(out / f"compare_{name}.png", f"Vehicle {name} errors", series, None, cols)
        figs.append(f"compare_{name}.png")
    md = ["# Runs compared: maximum absolute errors", "", text, "",
          *(f"- {lab}: {s['scenario']}, {s['hours']:g} h, seed {s['seed']}" for lab, s in zip(labels, summaries)),
          "", *(f"![{f}]({f})" for f in figs), ""]
    write_text_atomic(out / "compare.md", "\n".join(md))
    return out
