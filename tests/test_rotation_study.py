"""The rotation schemes' comparison (rotsins_mj.studies.rotation_study) on a short real run: two
schedules, three draws, 36 s of physics each (the 24 h measurement is in docs/validation.md)."""

import json

import numpy as np
import pytest

from rotsins_mj.jobs.montecarlo import METRICS
from rotsins_mj.studies.rotation_study import OUT, entry_scenario, run_entry, run_study

LABELS = ("still, parked", "still, four-position")
HOURS, DRAWS = 0.01, 3


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("rotation")
    return out, run_study(out, LABELS, HOURS, DRAWS, seed=5, jobs=2, report=lambda line: None)


def test_every_schedule_gets_the_same_draws_and_their_statistics(study):
    """Each entry: one member per draw, its maxima, their mean and 95th percentile; the draws
    differ from one another, and draw i is the same sensor draw on every schedule (both entries
    share the error preset, so their drawn biases are the same bytes)."""
    from rotsins_mj.jobs.montecarlo import member_seed
    from rotsins_mj.pipeline import error_models
    out, res = study
    assert list(res) == list(LABELS)
    for r in res.values():
        assert len(r["members"]) == DRAWS and r["hours"] == pytest.approx(HOURS)
        v = np.array([m["improved"]["pos_m"] for m in r["members"]])
        assert len(set(v)) == DRAWS
        st = r["stats"]["improved"]["pos_m"]
        assert st["mean"] == pytest.approx(v.mean()) and v.min() <= st["p95"] <= v.max()
        assert set(r["linear"]["improved"]) == set(METRICS) and "gyro z" in r["budget"]
    drawn = [error_models(entry_scenario(label, HOURS), member_seed(5, 1)).sensors.gyro.bias_fixed for label in LABELS]
    assert drawn[0].tobytes() == drawn[1].tobytes()
    saved = json.loads((out / f"{OUT}.json").read_text())
    assert saved["draws"] == DRAWS and list(saved["entries"]) == list(LABELS)
    assert (out / f"{OUT}.png").stat().st_size > 10_000
    assert "| still, four-position | improved |" in (out / f"{OUT}.md").read_text()


def test_the_linear_model_follows_draw_zero(study):
    """Over 36 s from the paper's initial errors the error is the initial errors' (the linear
    model's, without noise): draw 0's maximum position within 20 % of its prediction (the noise's
    share over 36 s)."""
    _, res = study
    for r in res.values():
        assert r["members"][0]["improved"]["pos_m"] == pytest.approx(r["linear"]["improved"]["pos_m"], rel=0.20)


def test_an_entry_is_the_same_bytes_for_the_same_seed(study):
    """Run again with the same seed (in this process): every maximum the same, to the bit."""
    _, res = study
    again = run_entry(LABELS[1], HOURS, DRAWS, 5)
    for a, b in zip(again["members"], res[LABELS[1]]["members"]):
        assert a == b
    assert again["linear"] == res[LABELS[1]]["linear"]
