"""Foot skating: a planted foot that slides is measured at its sliding speed, a lifted foot is not planted."""

import numpy as np

from nonstop.eval.viewer.feet import CONTACT_M, feet, skating
from nonstop.skeleton import JOINT_INDEX as J
from nonstop.spec import FPS


def test_a_sliding_planted_foot_and_a_lifted_one():
    T = 120
    pos = np.zeros((T, 24, 3))
    pos[:, :, 1] = 1.0  # everything high
    pos[:, J["left_foot"], 1] = 0.01  # the left ball on the floor, sliding 0.3 m/s in x
    pos[:, J["left_foot"], 0] = 0.3 * np.arange(T) / FPS
    pos[:, J["right_foot"], 1] = CONTACT_M + 0.05  # the right foot in the air
    pos[:, J["left_ankle"], 1] = pos[:, J["right_ankle"], 1] = 0.08
    f = feet(pos)
    assert f["planted"][:, 0].all() and not f["planted"][:, 1].any()
    assert np.allclose(f["speed"][:, 0], 0.3)
    s = skating(pos, seams=[60])
    assert abs(s["speed"] - 0.3) < 1e-9 and abs(s["seam_speed"] - 0.3) < 1e-9 and s["contact"] == 0.5
    still = pos.copy()
    still[:, J["left_foot"], 0] = 0.0
    assert skating(still)["speed"] == 0.0 and skating(still)["seam_speed"] is None
