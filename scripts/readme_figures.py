"""The README's pictures, headline table, sizes and times, from a real run of the main job.

    python scripts/readme_figures.py [--threads 2] [--run DIR [--time-log FILE]] [--no-screenshot]

Runs the main job (``rotsins run``: swing-four-position, its 4 h self-alignment then 24 h, seed 0;
or takes the finished run directory ``--run``, its wall and CPU time from ``--time-log``, the
output of ``/usr/bin/time -v rotsins run ...``, else its wall time from its summary.json), then
writes, small enough to commit:
- docs/position-errors.png: the run's position-error figure (its position.png), drawn again from
  its evaluation.h5 by the report's code as it is now;
- docs/viewer.png: the run in the viewer (``rotsins view``), a screenshot of Debian's headless
  Chromium driven by Playwright (pip install -e ".[test]"; .ci/run installs the browser);
- docs/readme-figures.json: what was measured (the run's wall time, its CPU time when this script
  ran it, the run directory's size and the playback file's per simulated hour) and the machine it
  was measured on (cores, CPU model from /proc/cpuinfo, the date);
- README.md, between its MARK_BEGIN and MARK_END lines: those figures in a sentence, and the
  comparison table of the schemes (report.table) with the command.
"""

import argparse
import json
import os
import re
import resource
import shutil
import subprocess
import sys
import time
from datetime import date, datetime, timezone
from pathlib import Path

from rotsins_mj import scenario
from rotsins_mj.io.run_dir import RunDir
from rotsins_mj.jobs import report

ROOT = Path(__file__).resolve().parents[1]
DOCS, README = ROOT / "docs", ROOT / "README.md"
MARK_BEGIN = "<!-- measured by scripts/readme_figures.py: begin -->"
MARK_END = "<!-- measured by scripts/readme_figures.py: end -->"
MB = 1e6


def screenshot(run_dir, path):
    from playwright.sync_api import sync_playwright
    browser = next(shutil.which(n) for n in ("chromium-headless-shell", "chromium") if shutil.which(n))
    proc = subprocess.Popen([sys.executable, "-m", "rotsins_mj.cli", "view", str(run_dir)], stdout=subprocess.PIPE,
                            text=True)
    try:
        url = re.search(r"http://127\.0\.0\.1:\d+/", proc.stdout.readline()).group(0)
        with sync_playwright() as pw:
            b = pw.chromium.launch(executable_path=browser,
                                   args=["--no-sandbox", "--enable-unsafe-swiftshader", "--use-angle=swiftshader"])
            page = b.new_page(viewport={"width": 1000, "height": 640})
            page.goto(url)
            page.wait_for_selector("canvas", timeout=30_000)
            page.locator("[role=slider]").first.wait_for(timeout=30_000)
            # an hour into the navigation (after the self-alignment), the table swinging
            page.get_by_label("jump to (s)").fill(f"{scenario.load('swing-four-position').nav_start + 3605:.0f}")
            page.get_by_role("button", name="Jump").click()
            time.sleep(8.0)                                  # the scene fades in
            page.evaluate("document.querySelectorAll('[class*=Notification]').forEach(e => e.remove())")
            page.screenshot(path=str(path))
            b.close()
    finally:
        proc.terminate()
        proc.wait(timeout=10)


def machine():
    """The machine's cores and CPU model (/proc/cpuinfo)."""
    cpuinfo = Path("/proc/cpuinfo").read_text() if Path("/proc/cpuinfo").exists() else ""
    model = re.search(r"^model name\s*:\s*(.+)$", cpuinfo, re.M)
    return {"cores": os.cpu_count(), "cpu_model": model.group(1).strip() if model else "unknown"}


def measure(run_dir, wall_s=None, cpu_s=None, threads=None):
    """The figures of a finished run directory: sizes from its files, the wall time this script
    measured (or the run's own, summary.json's wall_s), the CPU time where this script ran it."""
    summ = RunDir(run_dir).summary()
    al = summ.get("alignment")
    simulated_h = summ["hours"] + (al["duration_h"] if al else 0.0)
    size = sum(p.stat().st_size for p in Path(run_dir).iterdir() if p.is_file())
    return {"command": "rotsins run" + (f" --threads {threads}" if threads else ""),
            "scenario": summ["scenario"], "seed": summ["seed"], "navigation_h": summ["hours"], "simulated_h": simulated_h,
            "wall_s": round(wall_s if wall_s is not None else summ["wall_s"], 1),
            "cpu_s": None if cpu_s is None else round(cpu_s, 1),
            "run_dir_mb": round(size / MB, 1),
            "playback_mb_per_simulated_h": round((Path(run_dir) / "playback.h5").stat().st_size / MB / simulated_h, 2),
            "date": datetime.fromtimestamp((Path(run_dir) / "summary.json").stat().st_mtime, timezone.utc).date().isoformat(),
            "machine": machine()}


def gnu_time(text):
    """(wall, user + system CPU) seconds of ``/usr/bin/time -v``'s output."""
    field = lambda name: re.search(rf"{name}.*: (.+)$", text, re.M).group(1)
    h_m_s = [float(x) for x in field(r"Elapsed \(wall clock\) time").split(":")]
    wall = sum(x * 60 ** k for k, x in enumerate(reversed(h_m_s)))
    return wall, float(field("User time")) + float(field("System time"))


def sentence(m):
    """The README's measured figures in plain sentences."""
    mc = m["machine"]
    if m["cpu_s"] is None:
        time_ = f"It took {m['wall_s'] / 60:.1f} min"
    else:
        time_ = f"It took {m['wall_s'] / 60:.1f} min of wall time and {m['cpu_s'] / 60:.1f} min of CPU time"
        if m["cpu_s"] < 0.5 * m["wall_s"]:          # less than half a core: the machine was busy
            time_ += ", the cores shared with other jobs; on cores of its own it takes at most its CPU time"
    return (f"Measured on {m['date']} by `scripts/readme_figures.py`, with `{m['command']}` on {mc['cores']} cores "
            f"({mc['cpu_model']}). {time_}. The run directory holds {m['run_dir_mb']:.0f} MB, and its playback file "
            f"{m['playback_mb_per_simulated_h']:.1f} MB per simulated hour ({m['simulated_h']:g} h simulated, "
            f"seed {m['seed']}).")


def rewrite_readme(text, block):
    """README ``text`` with what lies between MARK_BEGIN and MARK_END replaced by ``block``."""
    i, j = text.index(MARK_BEGIN) + len(MARK_BEGIN), text.index(MARK_END)
    return text[:i] + "\n" + block.strip() + "\n" + text[j:]


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--threads", type=int, default=2, help="the main job's physics threads")
    ap.add_argument("--run", type=Path, help="a finished run directory of the main job instead of a new run")
    ap.add_argument("--time-log", type=Path, help="with --run: /usr/bin/time -v's output of that run")
    ap.add_argument("--no-screenshot", action="store_true", help="keep docs/viewer.png as it is")
    a = ap.parse_args()
    run_dir = a.run or ROOT / "runs" / f"readme-{date.today():%Y%m%d}"
    wall = cpu = None
    if a.run is None:
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "rotsins_mj.cli", "run", "--threads", str(a.threads), "--quiet",
                        "--out", str(run_dir)], check=True)
        wall = time.perf_counter() - t0
        usage = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = usage.ru_utime + usage.ru_stime
    if a.time_log:
        wall, cpu = gnu_time(a.time_log.read_text())
    m = measure(run_dir, wall, cpu, a.threads)
    run = RunDir(run_dir)
    evaluation, _ = run.evaluation()
    report.error_figure(DOCS / "position-errors.png", f"{m['scenario']}: vehicle position errors",
                        {k: v[0] for k, v in evaluation.items()}, {k: v[1] for k, v in evaluation.items()}, (5, 6, 7))
    if not a.no_screenshot:
        screenshot(run_dir, DOCS / "viewer.png")
    (DOCS / "readme-figures.json").write_text(json.dumps(m, indent=1) + "\n")
    table = report.table([run.summary()])
    README.write_text(rewrite_readme(README.read_text(), f"{sentence(m)}\n\n{table}\n"))
    print(f"wrote {DOCS}/position-errors.png, readme-figures.json{'' if a.no_screenshot else ', viewer.png'} and "
          f"README.md's measured block from {run_dir}")


if __name__ == "__main__":
    main()
