import numpy as np
import pytest

from rotsins_mj import earth
from rotsins_mj.model import DEFAULT_MODEL, load_rig


@pytest.fixture(scope="session")
def rig():
    """The shipped swing-table model with gravity at 30 deg latitude."""
    return load_rig(DEFAULT_MODEL, gravity=earth.gravity(np.deg2rad(30.0), 0.0))
