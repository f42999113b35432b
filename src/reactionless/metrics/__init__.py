"""Scalar measures of a run, computed from its sampled time series (numpy in, floats out)."""

from reactionless.metrics.core import attitude_change, max_jump, max_norm, momentum_drift

__all__ = ["attitude_change", "max_jump", "max_norm", "momentum_drift"]
