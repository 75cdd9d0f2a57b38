"""Print the shock absorber's coupled modes from the linearized model; --write stores them in the
MJCF file's custom numerics (mount_mode_hz, mount_mode_zeta), the documented design values that
tests/test_mount.py checks against a free-decay simulation.

    python scripts/mount_modes.py [--model models/swing_table.xml] [--write]
"""

import argparse
import re
from pathlib import Path

from rotsins_mj.sim.model import DEFAULT_MODEL, load_rig
from rotsins_mj.studies.mount_modes import linear_modes


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", default=str(DEFAULT_MODEL))
    ap.add_argument("--write", action="store_true", help="write the values into the model file")
    args = ap.parse_args()
    f, zeta, part = linear_modes(load_rig(args.model))
    print(" mode   freq (Hz)   damping ratio   mount participation")
    for i, (fi, zi, pi) in enumerate(zip(f, zeta, part)):
        print(f"  {i + 1}    {fi:8.3f}      {zi:.4f}          {pi:.3f}")
    if args.write:
        path = Path(args.model)
        text = path.read_text()
        for name, vals in (("mount_mode_hz", f), ("mount_mode_zeta", zeta)):
            data = " ".join(f"{v:.4f}" for v in vals)
            text, n = re.subn(rf'(<numeric name="{name}" data=")[^"]*(")', rf"\g<1>{data}\g<2>", text)
            if n != 1:
                raise SystemExit(f"{path}: no single <numeric name=\"{name}\"> to update")
        path.write_text(text)
        print(f"wrote the design modes into {path}")


if __name__ == "__main__":
    main()
