"""Experiments: the paper's comparison from one call (:func:`run_paper`), campaigns."""

from reactionless.experiments.campaign import Campaign, CampaignEntry, run_campaign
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
    "Campaign",
    "CampaignEntry",
    "OUR_PARAMETERS",
    "PAPER_SETUPS",
    "PAPER_START",
    "PAPER_TARGET",
    "PaperRun",
    "PaperSetup",
    "evaluate_claims",
    "paper_scenarios",
    "paper_setup",
    "run_campaign",
    "run_paper",
]
