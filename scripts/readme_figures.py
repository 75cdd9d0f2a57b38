"""The README's pictures and headline table, from a real run.

    python scripts/readme_figures.py [--hours 24] [--threads 2] [--run DIR]

Runs the main job (swing-four-position, seed 0; or takes the finished run directory ``--run``),
then writes, small enough to commit:
- docs/position-errors.png: the run's position-error figure (its position.png);
- docs/viewer.png: the run in the viewer (``rotsins view``), a screenshot of Debian's headless
  Chromium driven by Playwright (pip install -e ".[test]"; .ci/run installs the browser);
- docs/headline.md: the comparison table of the schemes (report.table), with the command.
"""

import argparse
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

from rotsins_mj.io.run_dir import RunDir
from rotsins_mj.jobs import report

DOCS = Path(__file__).resolve().parents[1] / "docs"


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
            page.get_by_label("jump to (s)").fill("3605")    # an hour in, the table swinging
            page.get_by_role("button", name="Jump").click()
            time.sleep(8.0)                                  # the scene fades in
            page.evaluate("document.querySelectorAll('[class*=Notification]').forEach(e => e.remove())")
            page.screenshot(path=str(path))
            b.close()
    finally:
        proc.terminate()
        proc.wait(timeout=10)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hours", type=float, default=24.0)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--run", type=Path, help="a finished run directory instead of a new run")
    a = ap.parse_args()
    run_dir = a.run or Path("runs") / f"readme-{a.hours:g}h"
    command = f"rotsins run swing-four-position --hours {a.hours:g} --threads {a.threads}"
    if a.run is None:
        subprocess.run([sys.executable, "-m", "rotsins_mj.cli", "run", "swing-four-position", "--hours",
                        str(a.hours), "--threads", str(a.threads), "--out", str(run_dir)], check=True)
    run = RunDir(run_dir)
    shutil.copy(run_dir / "position.png", DOCS / "position-errors.png")
    screenshot(run_dir, DOCS / "viewer.png")
    (DOCS / "headline.md").write_text(f"`{command}` (seed 0):\n\n{report.table([run.summary()])}\n")
    print(f"wrote {DOCS}/position-errors.png, viewer.png, headline.md from {run_dir}")


if __name__ == "__main__":
    main()
