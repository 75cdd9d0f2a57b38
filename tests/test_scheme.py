"""The scheme registry: what a scheme declares reaches every stage that iterates the schemes,
and names are checked in one line."""

import numpy as np
import pytest

from rotsins_mj import scenario
from rotsins_mj.evaluation.track import SchemeTracks
from rotsins_mj.io import dataset_format
from rotsins_mj.nav import scheme as scheme_mod
from rotsins_mj.nav.schemes import SCHEMES, check_names
from rotsins_mj.nav.schemes.improved import Improved
from rotsins_mj.pipeline import default_navigation, error_models, feed, ideal_chunks, Pipeline
from rotsins_mj.refusal import UserError


def test_every_scheme_declares_what_the_stages_need():
    assert list(SCHEMES) == sorted(SCHEMES, key=lambda n: (SCHEMES[n].order, n))
    for name, cls in SCHEMES.items():
        assert cls.name == name and cls.description and cls.colour.startswith("#") and len(cls.colour) == 7
        assert {"q_nb", "vel_enu", "lla"} <= set(cls.outputs) <= set(scheme_mod.FIELDS)
        assert dataset_format.nav_fields(name) == [k for k in dataset_format.NAV_FIELDS if k in cls.outputs]


def test_unknown_and_duplicate_names_are_refused():
    with pytest.raises(UserError, match=r"scheme 'nope': not a navigation scheme \(allowed: "):
        check_names(["improved", "nope"])
    with pytest.raises(ValueError, match="taken"):
        scheme_mod.register(type("Again", (Improved,), {"name": "improved"}))


def test_a_new_scheme_is_one_registration(monkeypatch):
    """A scheme registered under a new name is navigated and evaluated beside the others, with
    no other change: here the improved scheme again, which must then give the same bytes."""
    twin = type("Twin", (Improved,), {"name": "improved-twin", "order": 99})
    monkeypatch.setattr(scheme_mod, "_REGISTRY", dict(scheme_mod._REGISTRY))
    scheme_mod.register(twin)
    schemes = scheme_mod.registered()
    monkeypatch.setitem(SCHEMES, "improved-twin", twin)
    sc = scenario.load("static-reversal", hours=0.002)
    models = error_models(sc, 1)
    tracks = SchemeTracks(schemes, sc.imu_rate, every=20)
    feed(ideal_chunks(sc, models), Pipeline([tracks], models.sensors, default_navigation(sc, schemes), models.compensation))
    assert list(tracks)[-1] == "improved-twin"
    np.testing.assert_array_equal(tracks["improved-twin"].series(), tracks["improved"].series())
    np.testing.assert_array_equal(tracks["improved-twin"].frame_max, tracks["improved"].frame_max)
