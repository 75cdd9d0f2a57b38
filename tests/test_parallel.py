"""Parallel-in-time physics: segments simulated at once and stitched equal the sequential run.

The budget is the core pipeline's closure bounds (0.01 arcsec, 2e-4 m/s, 0.2 m): the stitched
stream must not add anything the closure could see. After the 10 s warm-up the servos' and the
mount's transients (decay times under 0.11 s) have fallen by more than e^-90, so what is left
is rounding: a few ulps of the joint angles (2.2e-16 at 1 rad), seen through the spline's
differences. Asserted: 1e-13 absolute on quantities of order one (angles, quaternions, increments
in rad and m/s), relative on larger ones. Even summed coherently over the run's 240 000 epochs,
1e-13 rad per increment is 2.4e-8 rad (0.005 arcsec), under the closure bound.
"""

import dataclasses

import numpy as np
import pytest

from rotsins_mj.sim import physics
from rotsins_mj import scenario
from rotsins_mj.sim.parallel import parallel_ideal_stream, segments
from rotsins_mj.pipeline import error_models
from rotsins_mj.sim.sequential import ideal_stream


def _differences(seq, par):
    """Largest difference and magnitude of every stream field, over the chunks."""
    assert [c.imu.i0 for c in par] == [c.imu.i0 for c in seq]
    diff, scale = {}, {}
    for a, b in zip(seq, par):
        for src, fields in ((("imu"), ("dtheta", "dvel")),
                            (("truth"), ("q_ns", "q_nb", "vel_enu", "lla", "turntable_angle", "mount", "drive"))):
            for k in fields:
                x, y = getattr(getattr(a, src), k), getattr(getattr(b, src), k)
                diff[k] = max(diff.get(k, 0.0), np.abs(x - y).max())
                scale[k] = max(scale.get(k, 0.0), np.abs(x).max())
    return diff, scale


def test_two_segments_in_parallel_equal_the_sequential_truth(capfd):
    """10 min of swing-four-position with the turntable's rate noise (0.0002 deg/s, the physics'
    only random input), cut in two 5 min segments run on two threads; the second starts as the
    turntable leaves its first dwell (at 300 s), its warm-up on the still table. The drive's
    state is handed to the second segment from a lead walked from step 0, so its perturbation is
    the sequential run's to the bit."""
    sc = scenario.load("swing-four-position", hours=10 / 60, alignment_hours=0)
    assert sc.errors["turntable"]["rate_instability_dps"] > 0
    models = error_models(sc, 5)
    seq = list(ideal_stream(sc, models.rig, drive=models.drive))
    assert len(segments(sc, segment_s=300)) == 2
    par = list(parallel_ideal_stream(sc, models.resolved, 5, threads=2, segment_s=300))
    diff, scale = _differences(seq, par)
    assert np.abs(seq[-1].truth.drive).max() > 0          # the rate noise is in the compared stream
    assert diff["drive"] == 0.0
    for k in diff:
        assert diff[k] <= 1e-13 * max(scale[k], 1.0), (k, diff[k], scale[k])
    assert "did not converge" not in capfd.readouterr().err


def test_a_warm_up_that_does_not_converge_is_reported_and_run_sequentially(capfd):
    """Segments warmed up for 0.1 s (the mount's decay time) begin near rest on a moving
    reference: their first knots are not the run's. The stream says so and falls back to sequential physics: the same stream,
    to the bit, from the first segment that failed."""
    sc = scenario.load("swing-four-position", hours=0.05, alignment_hours=0)
    models = error_models(sc, 5)
    seq = list(ideal_stream(sc, models.rig, drive=models.drive))
    par = list(parallel_ideal_stream(sc, models.resolved, 5, threads=2, segment_s=120, warmup_s=0.1))
    err = capfd.readouterr().err
    assert "the segment at 120 s did not converge in its 0.1 s warm-up" in err, err
    diff, _ = _differences(seq, par)
    assert max(diff.values()) == 0.0, diff


def test_drive_fast_forward_from_its_memory_equals_the_full_run():
    """A segment late in a run starts the drive's noise memory_steps back from rest instead of
    from step 0: after 40 time constants of the slowest filter (the 100 s angle leak) the start
    has fallen to e^-40 = 4e-18 of the state, below its rounding. Compared at 8e6 steps (twice
    the memory), where the turntable is moving, with the full iteration from step 0."""
    sc = scenario.load("swing-four-position", hours=3.0, alignment_hours=0)
    k = 8_000_000
    fast, full = error_models(sc, 5).drive, error_models(sc, 5).drive
    assert k > fast.memory_steps
    physics.fast_forward(sc, fast, k)
    block = 1 << 20
    for k0 in range(0, k, block):
        steps = np.arange(k0, min(k, k0 + block))
        full.perturb(k0, sc.turntable(steps / sc.physics_rate)[1])
    assert np.abs(full.angle).max() > 0 and np.abs(full.gm[0].x).max() > 0
    np.testing.assert_allclose(fast.angle, full.angle, rtol=1e-15, atol=0)
    np.testing.assert_allclose(fast.gm[0].x, full.gm[0].x, rtol=1e-15, atol=0)


def test_the_stream_is_the_same_bytes_on_one_thread_and_on_two():
    """The cut into segments is the scenario's alone and each segment is simulated from its own
    start whichever thread runs it, so 6 min of swing-four-position with the rate noise (the
    turntable leaving its first dwell at 300 s, in the third of three 2 min segments) gives every
    IdealChunk array bit for bit the same on one thread (the segments one after another) and on
    two."""
    sc = scenario.load("swing-four-position", hours=6 / 60, alignment_hours=0)
    models = error_models(sc, 5)
    assert len(segments(sc, segment_s=120)) == 3
    one, two = (list(parallel_ideal_stream(sc, models.resolved, 5, threads=n, segment_s=120)) for n in (1, 2))
    assert [c.imu.i0 for c in one] == [c.imu.i0 for c in two] and len(one) > 1
    assert np.abs(one[-1].truth.drive).max() > 0          # the rate noise is in the compared stream
    for a, b in zip(one, two):
        for src in ("imu", "truth"):
            for f in dataclasses.fields(getattr(a, src)):
                x, y = getattr(getattr(a, src), f.name), getattr(getattr(b, src), f.name)
                assert np.array_equal(x, y) if isinstance(x, np.ndarray) else x == y, (src, f.name, a.imu.i0)


def test_a_segment_tens_of_turns_into_a_continuous_rotation_equals_the_sequential_truth(capfd):
    """static-continuous at 30 deg/s for 200 s cut at 180 s: the second segment's warm-up begins
    14.2 turns from the reference pose. Settled there from the reference pose, its servos took
    that error in one step and MuJoCo diverged (from about 15 turns on, at 6 deg/s a quarter of
    an hour into the run); posed at the references first, the segment is the sequential run's to
    rounding (the module's budget)."""
    sc = scenario.load("static-continuous", hours=200 / 3600, alignment_hours=0).updated(
        {"turntable": {"steps": [{"angle_deg": 3600.0, "rate_dps": 30.0, "accel_dps2": 10.0}]}})
    models = error_models(sc, 5)
    seq = list(ideal_stream(sc, models.rig, drive=models.drive))
    assert seq[-1].truth.turntable_angle[-1, 0] > 2 * np.pi * 15
    par = list(parallel_ideal_stream(sc, models.resolved, 5, threads=2, segment_s=180))
    diff, scale = _differences(seq, par)
    for k in diff:
        assert diff[k] <= 1e-13 * max(scale[k], 1.0), (k, diff[k], scale[k])
    assert "did not converge" not in capfd.readouterr().err


def test_segments_of_a_voyage_equal_the_sequential_truth(capfd):
    """On a route (studies.VOYAGE: turns and speed changes from t = 0) the ship's acceleration on
    the mount and the deck's motion in the truth are functions of absolute time, so 6 min cut in
    three 2 min segments (the second's warm-up in the first turn, the third's in the second
    speed change) stitch to the sequential stream within the same 1e-13."""
    from rotsins_mj.studies import VOYAGE
    sc = scenario.load("swing-four-position", hours=0.1, alignment_hours=0, changes=[VOYAGE])
    models = error_models(sc, 5)
    seq = list(ideal_stream(sc, models.rig, drive=models.drive))
    assert len(segments(sc, segment_s=120)) == 3
    par = list(parallel_ideal_stream(sc, models.resolved, 5, threads=2, segment_s=120))
    diff, scale = _differences(seq, par)
    assert scale["vel_enu"] > 8.0                             # under way
    for k in diff:
        assert diff[k] <= 1e-13 * max(scale[k], 1.0), (k, diff[k], scale[k])
    assert "did not converge" not in capfd.readouterr().err


def test_the_heap_s_free_pages_are_given_back():
    """parallel._give_back_freed, called as each segment is consumed: 300 MB of blocks below the
    mmap threshold freed but for every tenth stay resident (glibc keeps the pages between the
    survivors), and are given back by it (measured 490 -> 221 MB resident)."""
    import psutil
    from rotsins_mj.sim import parallel
    if parallel._MALLOC_TRIM is None:
        pytest.skip("the C library has no malloc_trim")
    proc = psutil.Process()
    blocks = [bytearray(100_000) for _ in range(3000)]
    kept = blocks[::10]
    del blocks
    held = proc.memory_info().rss
    parallel._give_back_freed()
    assert held - proc.memory_info().rss > 200e6, (held, proc.memory_info().rss)
    assert len(kept) == 300
