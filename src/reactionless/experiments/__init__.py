"""Experiments: the paper's comparison from one call (:func:`run_paper`)."""

from reactionless.experiments.paper import (
    OUR_PARAMETERS,
    PAPER_SETUPS,
    PAPER_START,
    PAPER_TARGET,
    PaperRun,
    PaperSetup,
    evaluate_claims,
    paper_scenarios,
    paper_setup,
    run_paper,
)

__all__ = [
    "OUR_PARAMETERS",
    "PAPER_SETUPS",
    "PAPER_START",
    "PAPER_TARGET",
    "PaperRun",
    "PaperSetup",
    "evaluate_claims",
    "paper_scenarios",
    "paper_setup",
    "run_paper",
]
