"""rotsins-mj: a rotation-modulated strapdown INS simulated with MuJoCo and navigated.

Data flows one way: scenario -> physics -> truth -> ideal IMU -> errors -> navigation ->
evaluation -> report, dataset, viewer. Each stage is a streaming step over chunks.

Conventions (see README, "Frames and units"): n-frame East-North-Up; body (b, vehicle) and sensor
(s, IMU) frames x right, y forward, z up; the turntable turns about z. SI units inside, quaternions
w-first, time = integer sample index x period.
"""

__version__ = "0.1.0"


def numba_cache_dir(package=None):
    """Where the compiled kernels are cached: a directory named after the content of every source
    file of the package (default this one; ``package`` a directory). numba keys a cached function by its own file's stamp only, so a change in
    a function it inlines from another module (the chain walk into the IMU kernel) would leave a
    stale kernel in use; keyed by all sources, any change compiles afresh (once, about 10 s)."""
    import hashlib
    import os
    from pathlib import Path
    package = Path(__file__).parent if package is None else Path(package)
    h = hashlib.sha256()
    for p in sorted(package.rglob("*.py")):
        h.update(str(p.relative_to(package)).encode() + b"\0" + p.read_bytes())
    base = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return base / "rotsins-mj" / "numba" / h.hexdigest()[:16]


def _use_numba_cache():
    import os
    import sys
    if "NUMBA_CACHE_DIR" not in os.environ:            # the user's choice stands
        os.environ["NUMBA_CACHE_DIR"] = str(numba_cache_dir())
        if "numba" in sys.modules:                      # imported before us: its config is read already
            sys.modules["numba"].config.CACHE_DIR = os.environ["NUMBA_CACHE_DIR"]


_use_numba_cache()
