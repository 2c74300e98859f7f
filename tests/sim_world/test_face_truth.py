"""The simulator's ground-truth face: skin below the hairline in front of the ears, never hair."""

from __future__ import annotations

import numpy as np

from sim_world.face_truth import face_truth


def test_the_true_face_is_the_skin_in_front_and_never_the_hair(still_world):
    front, left = still_world.render("front"), still_world.render("left")
    face_front, face_left = face_truth(still_world.head, front), face_truth(still_world.head, left)
    assert not np.any(face_front & front.hair_mask) and not np.any(face_left & left.hair_mask)
    assert face_front.sum() > 5000, "seen from the front, the face is a large region"
    assert face_front.sum() > 3 * face_left.sum(), "from the side, little of it shows under the hair"
    ys, xs = np.nonzero(face_front)
    hair_rows = np.nonzero(front.hair_mask.any(axis=1))[0]
    assert ys.min() > hair_rows.min(), "the face starts below the top of the hair"
    assert abs(xs.mean() - front.K[0, 2]) < 40, "and lies in the middle of a front view"
    skin = front.rgb[face_front].astype(float).mean(axis=0)
    hair = front.rgb[front.hair_mask].astype(float).mean(axis=0)
    assert np.linalg.norm(skin - hair) > 40, "the face's colour is not the hair's"
