import numpy as np

from reactionless import builtin_model
from reactionless.dynamics import end_effector_position


def test_paper_robot_end_effector_matches_notes():
    model = builtin_model("paper-planar3")
    ee = end_effector_position(model, model.state([-1.3, 2.9, 2.6]))
    np.testing.assert_allclose(ee[:2], [0.248, -0.836], atol=1e-3)
    assert model.n == 3 and model.m == 1 and model.degree_of_redundancy == 2
