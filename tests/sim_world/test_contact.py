import time

import numpy as np

from sim_world.strokes import surface_stroke


def _pose_at_height(world, height_m):
    """A comb over the back of the head with its tips `height_m` above the scalp (negative: into it)."""
    T_local = surface_stroke(world.head, world.style, np.array([-0.08, 0.0, 0.06]), 0.0, height_m)[0]
    return world.head_pose(0.0) @ T_local


def test_force_is_zero_above_the_hair_small_in_it_and_large_in_the_scalp(still_world):
    force = lambda h: still_world.contact_force(_pose_at_height(still_world, h)).force_n  # noqa: E731
    assert force(0.06) == 0.0
    assert 0.2 < force(0.004) < 5.0
    assert force(-0.01) >= 15.0
    heights = np.linspace(0.05, -0.012, 40)
    forces = np.array([force(h) for h in heights])
    assert (np.diff(forces) >= -1e-9).all()  # never less force for pressing deeper


def test_force_pushes_the_comb_out_of_the_head(still_world):
    T = _pose_at_height(still_world, -0.005)
    c = still_world.contact_force(T)
    assert c.scalp_depth_m > 0.004
    assert np.dot(c.force_base, -T[:3, 2]) > 0.9 * c.force_n  # against the teeth


def test_contact_is_cheap_enough_for_100_hz(still_world):
    T = _pose_at_height(still_world, 0.004)
    still_world.contact_force(T)
    batches = []
    for _ in range(5):  # the median of batches, so one busy moment on a shared machine does not decide
        start = time.perf_counter()
        for _ in range(50):
            still_world.contact_force(T)
        batches.append((time.perf_counter() - start) / 50)
    # A guard against a pathological regression, not the figure: the 100 Hz loop has 10 ms a cycle
    # (docs/sim.md gives the measured cost, 0.3-0.7 ms, from `python -m studies.sim_measure contact`).
    assert sorted(batches)[2] < 0.005
