"""Names, units and number formats for what ``metrics.json`` records.

The report shows each metric with a readable name and its unit; angles in radians are shown
in degrees too. Keys this table does not know get a name and a unit from their suffix
(``_rad_s``, ``_m``, ``_nm`` ...), so a strategy's new metrics still read well.
"""

from __future__ import annotations

import math

#: Known metrics: key -> (name, unit). The order is the order of the report's tables.
METRIC_NAMES: dict[str, tuple[str, str]] = {
    "status": ("status", ""),
    "message": ("how it ended", ""),
    "model": ("model", ""),
    "captured": ("captured the target", ""),
    "capture_time_s": ("capture time", "s"),
    "final_position_error_m": ("final end-effector error", "m"),
    "min_position_error_m": ("closest approach to the target", "m"),
    "capture_tolerance_m": ("capture tolerance", "m"),
    "target_m": ("target", "m"),
    "final_ee_position_m": ("final end-effector position", "m"),
    "base_attitude_change_rad": ("base attitude change", "rad"),
    "max_base_angular_velocity_rad_s": ("max base angular velocity", "rad/s"),
    "max_base_angular_velocity_change_rad_s": ("max base angular-velocity change", "rad/s"),
    "max_base_displacement_m": ("max base displacement", "m"),
    "peak_coupling_momentum_nms": ("peak coupling momentum |H~bm qd|", "N m s"),
    "max_abs_torque_nm": ("max |joint torque|", "N m"),
    "max_torque_jump_nm": ("max torque jump between samples", "N m"),
    "min_singularity_index": ("min singularity index S, eq. (18)", ""),
    "singularity_threshold": ("singularity threshold", ""),
    "singular_time_s": ("singular at", "s"),
    "primitive_switches": ("primitive switches", ""),
    "planning_steps": ("planning steps", ""),
    "stage_switch_time_s": ("stage switch", "s"),
    "momentum_drift_rel": ("momentum drift (relative)", ""),
    "duration_s": ("simulated time", "s"),
    "samples": ("samples", ""),
    "sim_wall_time_s": ("wall time, simulation", "s"),
    "wall_time_s": ("wall time, planning and simulation", "s"),
    "rhs_evaluations": ("right-hand-side evaluations", ""),
}

#: Rows of the paper's summary table (one column per strategy).
SUMMARY_KEYS = (
    "status", "captured", "capture_time_s", "final_position_error_m", "min_position_error_m",
    "base_attitude_change_rad", "max_base_angular_velocity_change_rad_s",
    "peak_coupling_momentum_nms", "max_abs_torque_nm", "max_torque_jump_nm",
    "min_singularity_index", "singular_time_s", "primitive_switches", "duration_s", "wall_time_s",
)

#: Unit suffixes of metric keys, longest first: suffix -> unit.
_SUFFIX_UNITS = (("_kg_m2", "kg m^2"), ("_rad_s", "rad/s"), ("_nms", "N m s"),
                 ("_m_s", "m/s"), ("_1_s", "1/s"), ("_rad", "rad"), ("_nm", "N m"),
                 ("_ns", "N s"), ("_kg", "kg"), ("_m", "m"), ("_j", "J"), ("_s", "s"))


def metric_name(key: str) -> tuple[str, str]:
    """Return (readable name, unit) of a metrics key."""
    if key in METRIC_NAMES:
        return METRIC_NAMES[key]
    for suffix, unit in _SUFFIX_UNITS:
        if key.endswith(suffix) and len(key) > len(suffix):
            return key[: -len(suffix)].replace("_", " "), unit
    return key.replace("_", " "), ""


def number(value: float) -> str:
    """Format a float with four significant digits (``-`` when it is not finite)."""
    if not math.isfinite(value):
        return "-"
    if value == 0:
        return "0"
    return f"{value:.4g}"


def is_scalar(value) -> bool:
    """Tell whether ``value`` is shown in one cell (not a list of records or a table)."""
    if isinstance(value, dict):
        return False
    if isinstance(value, list):
        return all(not isinstance(v, dict | list) for v in value)
    return True


def show(value, unit: str = "") -> str:
    """Format a JSON value for a table cell, with its unit (degrees added for radians)."""
    if value is None:
        return "none"
    if isinstance(value, bool):
        return "yes" if value else "no"
    if isinstance(value, int):
        return f"{value} {unit}".rstrip()
    if isinstance(value, float):
        text = f"{number(value)} {unit}".rstrip()
        if unit in ("rad", "rad/s") and math.isfinite(value):
            text += f" ({number(math.degrees(value))} {'deg' if unit == 'rad' else 'deg/s'})"
        return text
    if isinstance(value, list):
        items = ", ".join(show(v) for v in value)
        return f"[{items}] {unit}".rstrip()
    if isinstance(value, dict):
        return ", ".join(f"{k} = {show(v)}" for k, v in value.items())
    return f"{value} {unit}".rstrip()


def show_in(value, unit: str) -> str:
    """Format a value for the summary table: radians converted to degrees, no unit text."""
    if isinstance(value, float) and not isinstance(value, bool) and unit in ("rad", "rad/s"):
        return number(math.degrees(value)) if math.isfinite(value) else "-"
    if isinstance(value, float):
        return number(value)
    return show(value)


def summary_unit(unit: str) -> str:
    """The unit a summary row is shown in (degrees instead of radians)."""
    return {"rad": "deg", "rad/s": "deg/s"}.get(unit, unit)


def flatten(table: dict, prefix: str = "") -> list[tuple[str, object]]:
    """Flatten nested dicts into (``a.b.c``, value) pairs, in order."""
    out: list[tuple[str, object]] = []
    for key, value in table.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict) and value:
            out += flatten(value, f"{name}.")
        else:
            out.append((name, value))
    return out
