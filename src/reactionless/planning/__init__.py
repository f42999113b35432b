"""Planning and control strategies (Sec. III-IV of the paper), behind one registry."""

from reactionless.planning import (  # noqa: F401  (each module registers its strategy)
    capture,
    hdc,
    hybrid,
    joint_space,
    joint_trajectory,
    task_space,
)
from reactionless.planning.base import (
    STRATEGIES,
    RunContext,
    Strategy,
    StrategyParams,
    parse_params,
    register,
    run_strategy,
)

__all__ = [
    "STRATEGIES",
    "RunContext",
    "Strategy",
    "StrategyParams",
    "parse_params",
    "register",
    "run_strategy",
]
