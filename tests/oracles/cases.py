"""The start configurations the oracle tests share, on the two built-in models."""

MODELS = ["paper-planar3", "satellite-7dof"]
PAPER_Q0 = [-1.3, 2.9, 2.6]  # the paper's start, rad
ARM_Q0 = [0.3, 0.7, -0.4, 1.3, 0.5, 0.8, 0.2]  # satellite-7dof's documented start, rad


def start(model):
    """The shared start :class:`State` of ``model`` (at rest, base at the origin)."""
    return model.state(PAPER_Q0 if model.n == 3 else ARM_Q0)
