"""Studies and the checks that verify the package: the closure of the ideal chain, the linear
model against the physics, the alignment's limits, the shock absorber's modes, the rotation
schemes' comparison, the dwell against the Schuler period (dwell), the paper reproduced (paper),
analytic increment streams (synthetic), the dual-axis model's shared schedule
(dual_axis.toml, DUAL_AXIS) and the moving base's route of quick manoeuvres (voyage_closure.toml,
VOYAGE). The scripts in scripts/ are their entry points."""

from pathlib import Path

#: The changes that put a scenario on the dual-axis model, both axes indexing (its comments say how).
DUAL_AXIS = Path(__file__).resolve().parent / "dual_axis.toml"

#: The changes that put a scenario on a route of quick turns and speed changes (its comments say which).
VOYAGE = Path(__file__).resolve().parent / "voyage_closure.toml"
