"""Planning and control strategies (Sec. III-IV of the paper), behind one registry."""

from reactionless.planning import hdc, hybrid, joint_trajectory, task_space  # noqa: F401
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
