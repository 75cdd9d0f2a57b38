"""Benchmark of ``rotsins view`` on a 24 h run: time to open, memory of the server.

Running 24 h of physics takes most of an hour, so the run directory is synthesized, quickly, with
the layout ``rotsins run`` writes (rotsins_mj/io/dataset_writer.py, rotsins_mj/io/run_dir.py):
run.h5 with /time, every /truth array and /nav/<scheme>/ for both schemes at 200 Hz (17.28 million
epochs), chunked and compressed as DatasetWriter writes them; evaluation.h5 with /<scheme>/series
and /linear at 1 Hz; summary.json. The truth is the scenario's own commanded motion (swing profiles,
turntable schedule) with a small mount wobble; the schemes' attitudes are the truth turned by a few
arcseconds. /imu, /imu_ideal, /encoder and /errors, which the viewer never reads, are created with
their full shapes (the reader checks them) but left unwritten: HDF5 stores no chunks for them and
reads them as zeros.

Measured, with the server started as a user starts it (the installed command in a subprocess):
    url_s     command start -> URL printed (the run opened, server listening; each tab's scene is
              built and posed when it connects, within page_s)
    page_s    command start -> headless Chromium (launched before) has the page with its canvas and
              the time slider over the whole run: what a user waits for
    jump_s    slider to the end of the run (24 h) -> the readout shows that time
    play      10 s at 10000x real time (the frames the server manages, each one epoch read lazily)
    peak RSS of the server process (VmHWM), MB

    python scripts/bench_viewer.py [--hours 24] [--dir runs/bench/viewer-24h] [--rebuild]
"""

import argparse
import json
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import tomli_w

from rotsins_mj import scenario
from rotsins_mj.io.dataset_format import LAYOUT, SCHEMA_VERSION, shape
from rotsins_mj.pipeline import error_models
from rotsins_mj.rotations import dcm_to_quat, euler_to_dcm, quat_about_z, quat_mul, rotvec_to_quat
from rotsins_mj.units import ARCSEC

ROWS_PER_CHUNK = 8192            # as DatasetWriter
BLOCK = 1 << 20                  # rows synthesized at a time
SCHEMES = ("conventional", "improved")
COLUMNS = "t_s roll_rad pitch_rad heading_rad vel_east_mps vel_north_mps pos_north_m pos_east_m pos_h_m"


def _ds(g, name, n, width):
    rows = (n,) if width == 0 else (n, width)
    return g.create_dataset(name, shape=rows, dtype="f8", chunks=(ROWS_PER_CHUNK,) + rows[1:],
                            compression="gzip", compression_opts=1, shuffle=True)


def synthesize(out, hours):
    """Write the run directory ``out`` for swing-four-position over ``hours``."""
    sc = scenario.load("swing-four-position", hours=hours, alignment_hours=0)
    models = error_models(sc, 0)
    n = sc.n_epochs + 1
    out.mkdir(parents=True, exist_ok=True)
    with h5py.File(out / "run.h5.part", "w") as f:
        f.attrs.update(complete=True, schema_version=SCHEMA_VERSION, scenario_toml=sc.to_toml(), scenario_name=sc.name,
                       seed=0, imu_rate_hz=float(sc.imu_rate), physics_rate_hz=float(sc.physics_rate),
                       latitude_rad=sc.latitude, longitude_rad=sc.longitude, height_m=sc.height,
                       rotsins_version="bench", mujoco_version="bench", errors_toml=tomli_w.dumps(models.resolved),
                       turntable_axes="z")
        for path, (kind, trailing, _) in LAYOUT.items():
            if path.split("/")[0] in ("imu", "imu_ideal", "encoder", "errors"):
                width = shape(trailing, 1)
                rows_ = width if kind == "run" else (n - (kind == "interval"),) + width
                f.create_dataset(path, shape=rows_, dtype="f8", chunks=None if kind == "run" else
                                 (ROWS_PER_CHUNK,) + width, compression=None if kind == "run" else "gzip")
        time_ds = f.create_dataset("time", shape=(n,), dtype="f8", chunks=(ROWS_PER_CHUNK,), compression="gzip",
                                   compression_opts=1)
        truth = {k: _ds(f, f"truth/{k}", n, w) for k, w in
                 {"q_ns": 4, "q_nb": 4, "vel_enu": 3, "lla": 3, "turntable_angle": 1, "mount": 6, "drive": 1}.items()}
        nav = {s: {k: _ds(f, f"nav/{s}/{k}", n, w) for k, w in
                   {"q_nb": 4, "vel_enu": 3, "lla": 3, **({"q_ns": 4} if s == "improved" else {})}.items()}
               for s in SCHEMES}
        for i0 in range(0, n, BLOCK):
            i = np.arange(i0, min(i0 + BLOCK, n))
            t = i / sc.imu_rate
            roll, pitch, yaw = (sc.swing[a](t)[0] for a in ("roll", "pitch", "azimuth"))
            q_nb = dcm_to_quat(euler_to_dcm(roll, pitch, yaw))
            angle = sc.turntable(t)[0]                              # (n, 1): the z axis
            q_ns = quat_mul(q_nb, quat_about_z(angle[:, 0]))
            mount = np.stack([2e-6 * np.sin(0.7 * t + k) for k in range(6)], -1) + [0, 0, -2.4e-4, 0, 0, 0]
            lla = np.tile([sc.latitude, sc.longitude, sc.height], (len(i), 1))
            rows = slice(i[0], i[-1] + 1)
            time_ds[rows] = i / sc.imu_rate
            for k, v in {"q_ns": q_ns, "q_nb": q_nb, "vel_enu": np.zeros((len(i), 3)), "lla": lla,
                         "turntable_angle": angle, "mount": mount, "drive": np.zeros((len(i), 1))}.items():
                truth[k][rows] = v
            for j, s in enumerate(SCHEMES):
                err = rotvec_to_quat(np.stack([np.full(len(i), (5.0 + j) * ARCSEC), -3.0 * ARCSEC * np.sin(t / 5000.0),
                                               20.0 * ARCSEC * np.cos(t / 9000.0)], -1))
                nav[s]["q_nb"][rows] = quat_mul(err, q_nb)
                nav[s]["vel_enu"][rows] = 1e-3 * np.sin(t / 5064.0)[:, None] * [1, 1, 0]
                nav[s]["lla"][rows] = lla
                if s == "improved":
                    nav[s]["q_ns"][rows] = quat_mul(err, q_ns)
            print(f"\rsynthesized {rows.stop / n:6.1%}", end="", flush=True)
    print()
    (out / "run.h5.part").rename(out / "run.h5")
    t = np.arange(0, hours * 3600 + 1)
    series = np.column_stack([t] + [np.sin(t / p) * a for p, a in
                                    ((5064, 5e-5), (7000, 5e-5), (9000, 3e-4), (5064, 1e-3), (4000, 1e-3),
                                     (8000, 500.0), (6000, 500.0), (1e9, 0.0))])
    with h5py.File(out / "evaluation.h5", "w") as f:
        for s in SCHEMES:
            for kind in ("series", "linear"):
                f.create_dataset(f"{s}/{kind}", data=series).attrs["columns"] = COLUMNS
    keys = COLUMNS.split()[1:]
    summary = {"scenario": sc.name, "hours": hours, "seed": 0,
               "schemes": {s: {"max_abs": dict.fromkeys(keys, 1.0), "final": dict.fromkeys(keys, 0.5)} for s in SCHEMES}}
    (out / "summary.json").write_text(json.dumps(summary, indent=1))


def peak_rss_mb(pid):
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmHWM:"):
            return int(line.split()[1]) / 1024
    return float("nan")


def measure(run_dir, hours):
    from playwright.sync_api import sync_playwright

    browser = shutil.which("chromium-headless-shell") or shutil.which("chromium")
    with sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=browser,
                               args=["--no-sandbox", "--enable-unsafe-swiftshader", "--use-angle=swiftshader"])
        page = b.new_page(viewport={"width": 1000, "height": 700})
        t0 = time.perf_counter()
        proc = subprocess.Popen([sys.executable, "-m", "rotsins_mj.cli", "view", str(run_dir)],
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
        try:
            line = proc.stdout.readline()
            url_s = time.perf_counter() - t0
            url = re.search(r"http://\S+/", line).group(0)
            page.goto(url)
            page.wait_for_selector("canvas")
            slider = page.locator(f"[role=slider][aria-valuemax='{hours * 3600:g}']").first
            slider.wait_for()
            page_s = time.perf_counter() - t0
            t1 = time.perf_counter()
            slider.focus()
            page.keyboard.press("End")
            h = int(hours)
            page.get_by_text(f"t = {h}:{int(round((hours - h) * 60)):02d}:00.00").wait_for(timeout=60_000)
            jump_s = time.perf_counter() - t1
            page.keyboard.press("Home")
            page.get_by_text("t = 0:00:00.00").wait_for(timeout=60_000)
            page.get_by_label("speed (x real time)").click()
            page.get_by_role("option", name="10000", exact=True).click()
            page.get_by_role("button", name="Play").click()
            time.sleep(10.0)
            readout = page.locator("text=/\\(\\d+\\.\\d\\d s\\)/").first.inner_text()
            played = re.search(r"\(([\d.]+) s\)", readout)
            b.close()
            rss = peak_rss_mb(proc.pid)
        finally:
            proc.terminate()
            proc.wait(timeout=10)
    return dict(url_s=url_s, page_s=page_s, jump_s=jump_s,
                played_s=float(played.group(1)) if played else float("nan"), peak_rss_mb=rss)


def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--hours", type=float, default=24.0)
    p.add_argument("--dir", type=Path, default=Path("runs/bench/viewer-24h"))
    p.add_argument("--rebuild", action="store_true", help="synthesize the run directory again")
    a = p.parse_args()
    if a.rebuild or not (a.dir / "run.h5").is_file():
        t = time.perf_counter()
        synthesize(a.dir, a.hours)
        size = (a.dir / "run.h5").stat().st_size / 1e9
        print(f"synthesized {a.dir} ({size:.2f} GB run.h5) in {time.perf_counter() - t:.0f} s")
    r = measure(a.dir, a.hours)
    print(f"{a.hours:g} h run: URL after {r['url_s']:.2f} s, page with canvas and slider after {r['page_s']:.2f} s, "
          f"jump to the end {r['jump_s']:.2f} s; 10 s of play at 10000x reached t = {r['played_s']:.0f} s; "
          f"server peak RSS {r['peak_rss_mb']:.0f} MB")
    ok = r["page_s"] < 10.0 and r["peak_rss_mb"] < 1024.0
    print("within bounds (open < 10 s, < 1 GB)" if ok else "OUT OF BOUNDS (open < 10 s, < 1 GB)")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
