"""Experiments: the paper's comparison from one call (:func:`run_paper`)."""

from reactionless.experiments.paper import (
    OUR_PARAMETERS,
    PAPER_START,
    PAPER_TARGET,
    PaperRun,
    evaluate_claims,
    paper_scenarios,
    run_paper,
)

__all__ = [
    "OUR_PARAMETERS",
    "PAPER_START",
    "PAPER_TARGET",
    "PaperRun",
    "evaluate_claims",
    "paper_scenarios",
    "run_paper",
]
