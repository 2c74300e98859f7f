"""Head tracking on rendered spheres whose motion is known."""

from __future__ import annotations

import numpy as np

from services.segmenter.head_tracking import ReferenceSurface, track
from sim_world import sphere_scene as hs

T_BASE_CAM = hs.camera_pose("left")


def moved_centre(motion) -> np.ndarray:
    """How far the tracked motion moves the head centre (base frame, m)."""
    M = motion.in_base(T_BASE_CAM)
    return M[:3, :3] @ hs.HEAD_CENTRE_M + M[:3, 3] - hs.HEAD_CENTRE_M


def lumpy_head(shift_base: np.ndarray) -> np.ndarray:
    """Depth (mm) of a head-sized sphere with two smaller ones on it, off one line (so that no
    motion slides the shape onto itself), all moved by shift_base (3,) m."""
    spheres = (([0.0, 0.0, 0.0], 0.1), ([0.0, 0.0, 0.08], 0.06), ([0.07, 0.05, -0.02], 0.04))
    depth = np.zeros((480, 640), np.uint16)
    for offset, radius in spheres:
        one = hs.render_sphere_depth(T_BASE_CAM, centre=hs.HEAD_CENTRE_M + offset + shift_base, radius_m=radius)
        depth = np.where(depth == 0, one, np.where(one == 0, depth, np.minimum(depth, one)))
    return depth.astype(np.uint16)


def test_the_motion_of_a_moved_shape_is_found_from_the_centroid_start():
    reference_depth = lumpy_head(np.zeros(3))
    reference = ReferenceSurface.from_frame(reference_depth, reference_depth > 0, hs.KINECT_K)
    shift = np.array([0.06, -0.03, 0.02])
    depth = lumpy_head(shift)
    motion = track(reference, depth, depth > 0, hs.KINECT_K)
    assert motion.ok and motion.matched > 300
    assert np.linalg.norm(moved_centre(motion) - shift) < 0.002, moved_centre(motion)
    R = motion.in_base(T_BASE_CAM)[:3, :3]
    assert np.degrees(np.arccos(np.clip((np.trace(R) - 1) / 2, -1, 1))) < 1.0


def test_a_small_move_is_found_to_the_millimetre_and_too_little_hair_is_not_ok():
    reference_depth = lumpy_head(np.zeros(3))
    reference = ReferenceSurface.from_frame(reference_depth, reference_depth > 0, hs.KINECT_K)
    shift = np.array([0.0, 0.01, 0.0])
    depth = lumpy_head(shift)
    motion = track(reference, depth, depth > 0, hs.KINECT_K)
    assert np.linalg.norm(moved_centre(motion) - shift) < 0.001, moved_centre(motion)
    assert not track(reference, depth, np.zeros(depth.shape, bool), hs.KINECT_K).ok
