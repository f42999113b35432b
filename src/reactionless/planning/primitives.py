"""Primitives of holonomic distribution control (Sec. III-B, eq. 12-13).

A primitive actuates ``m + 1`` joints and servo-locks the others. The reactionless
constraint restricted to the actuated columns, ``H~bm^a qd^a = 0`` with ``H~bm^a`` of shape
(m, m + 1), has a one-dimensional null space; the primitive moves along its unit vector,
with a sign. There are ``C(n, m + 1)`` joint subsets and two signs each: 6 primitives for
the planar 3-link robot (n = 3, m = 1), 70 for a 7-DOF spatial arm (n = 7, m = 3).

The null direction is the generalized cross product of the rows of ``H~bm^a``: entry ``i``
is ``(-1)^i det(H~bm^a without column i)``. It is a smooth function of the configuration
(no sign flips as long as ``H~bm^a`` keeps full rank), which gives each sign a consistent
meaning along a path. Moving along it equals eq. (13) with ``zeta_dot`` chosen along the
null direction: ``(E - H^+ H) zeta_dot = zeta_dot``.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import combinations

import numpy as np

from reactionless.dynamics.reactionless import null_direction, primitive_joint_rates
from reactionless.planning.common import joint_limit_event
from reactionless.planning.kinematics import ZeroMomentumKinematics
from reactionless.planning.reference import (
    REFERENCE_ATOL,
    REFERENCE_RTOL,
    Reference,
    integrate_reference,
)

__all__ = ["AT_REST", "BLEND_TIME", "DEGENERATE_FRACTION", "Primitive", "blend_breakpoints",
           "blend_start_rates",
           "blend_weight", "degenerate_margin", "degenerate_margins", "null_direction",
           "primitive_rates", "primitive_reference", "primitives"]


@dataclass(frozen=True)
class Primitive:
    """One primitive: actuated joints (0-based), subset number (1-based) and sign (+1/-1)."""

    number: int
    sign: int
    joints: tuple[int, ...]

    @property
    def label(self) -> str:
        """Paper-style label, e.g. ``"P+1"`` (joints 1 and 2, positive sign)."""
        return f"P{'+' if self.sign > 0 else '-'}{self.number}"

    @property
    def code(self) -> int:
        """Signed subset number, ``sign * number`` (for plotting which primitive ran)."""
        return self.sign * self.number


def primitives(n: int, m: int) -> list[Primitive]:
    """All primitives for ``n`` joints and ``m`` constraints: ``2 C(n, m + 1)`` of them.

    Subsets are numbered in lexicographic order, so for n = 3, m = 1: P1 = joints (1, 2),
    P2 = (1, 3), P3 = (2, 3), as in the paper. Order: P+1, P-1, P+2, P-2, ...
    """
    if not 0 < m < n:
        raise ValueError(f"primitives need 0 < m < n, got n = {n}, m = {m}")
    return [Primitive(k, sign, joints)
            for k, joints in enumerate(combinations(range(n), m + 1), start=1) for sign in (1, -1)]


def primitive_rates(Hbm: np.ndarray, primitive: Primitive, speed: float,
                    *, degenerate: float = 1e-9) -> np.ndarray:
    """Joint rates (n,) rad/s of ``primitive`` at a configuration with ``H~bm`` (m, n).

    The actuated joints move with ``speed`` (the norm of ``zeta_dot``, rad/s) along the
    signed unit null direction; locked joints have zero rate. Where the null direction
    degenerates (norm below ``degenerate``, ``H~bm^a`` loses rank) the primitive is
    unavailable and the rates are zero. :func:`~reactionless.dynamics.primitive_joint_rates`
    of the primitive's joints and sign.
    """
    return primitive_joint_rates(Hbm, primitive.joints, primitive.sign, speed,
                                 degenerate=degenerate)


#: Time over which a window's primitive takes over from the previous one's rates, s
#: (:func:`blend_weight`; computed-torque runs only).
BLEND_TIME = 0.5


def blend_weight(t, t0: float, duration: float):
    """Smoothstep ``3 s^2 - 2 s^3`` of ``s = (t - t0) / duration`` clipped to [0, 1].

    The new primitive's share of the joint rates at ``t`` (s, a float or an array) in a
    switch that starts at ``t0``: C1, so the reference's accelerations stay continuous.
    """
    s = np.clip((np.asarray(t, dtype=float) - t0) / duration, 0.0, 1.0)
    return s * s * (3.0 - 2.0 * s)


#: What a blend starts from when the arm is at rest: no primitive, zero rates.
AT_REST = Primitive(0, 0, ())


def blend_start_rates(Hbm: np.ndarray, blend_from: Primitive, speed: float) -> np.ndarray:
    """The rates (n,) a blend starts from: ``blend_from``'s at ``H~bm`` (m, n), or zero."""
    if blend_from == AT_REST:
        return np.zeros(Hbm.shape[-1])
    return primitive_rates(Hbm, blend_from, speed)


#: A primitive's reference stops where its null direction's norm ``|c|`` falls to this
#: fraction of ``||H~bm||_F^m`` (the largest a minor can be): there ``H~bm^a`` is about to
#: lose rank, the unit direction ``c / |c|`` turns ever faster and flips where ``c = 0``.
DEGENERATE_FRACTION = 1e-6


def degenerate_margin(Hbm: np.ndarray, primitive: Primitive) -> float:
    """``|c| - DEGENERATE_FRACTION ||H~bm||_F^m``: negative where the primitive degenerates.

    The stop condition of :func:`primitive_reference` (``Hbm`` (m, n), kg m^2; ``c`` the
    :func:`null_direction` of the actuated columns).
    """
    return degenerate_margins(Hbm, primitive.joints)


def degenerate_margins(Hbm: np.ndarray, joints: np.ndarray, *,
                       fraction: float = DEGENERATE_FRACTION):
    """:func:`degenerate_margin` of ``H~bm`` (m, n) or (K, m, n), kg m^2.

    ``joints`` (m + 1,) or (K, m + 1): the actuated joints (0-based), per configuration for
    a stack. Returns a float or (K,). ``fraction`` replaces :data:`DEGENERATE_FRACTION`.
    """
    if Hbm.ndim == 2:
        c = null_direction(Hbm[:, list(joints)])
        m = Hbm.shape[0]
        return float(np.linalg.norm(c)) - fraction * float(np.linalg.norm(Hbm)) ** m
    K, m, _ = Hbm.shape
    c = null_direction(np.swapaxes(Hbm[np.arange(K)[:, None], :, joints], 1, 2))
    H_norm = np.sqrt(np.einsum("kij,kij->k", Hbm, Hbm))
    return np.sqrt(np.einsum("ij,ij->i", c, c)) - fraction * H_norm**m


def primitive_reference(model, state, t0: float, t1: float, primitive: Primitive, *,
                        speed: float, knot_dt: float, kin=None, rtol: float = REFERENCE_RTOL,
                        atol: float = REFERENCE_ATOL, blend_from: Primitive | None = None):
    """The zero-momentum reference of ``primitive`` from ``state`` over [t0, t1] (s).

    Knots every ``knot_dt`` s, DOP853 at ``rtol``, ``atol``; ``speed`` is ``|zeta_dot|`` of
    eq. (13), rad/s. The reference ends (status ``"degenerate"``, held from there on) where
    :func:`degenerate_margin` falls to zero, and (status ``"joint_limit"``) where a joint
    reaches a position limit of the model (HDC then evaluates the other primitives: one
    that stops at once brings no progress); a primitive degenerate at the start does not
    move.

    With ``blend_from`` (the primitive that ran before ``t0``, or :data:`AT_REST`) the rates
    start as that primitive's (or zero) and become this one's over :data:`BLEND_TIME`
    (:func:`blend_weight`). Both are null-space rates of the same configuration, so the
    blend is exactly reactionless.
    """
    kin = kin or ZeroMomentumKinematics(model, state)
    y0 = kin.initial_vector(state)
    if blend_from == primitive:
        blend_from = None

    def law(t, y, terms):
        rates = primitive_rates(terms.Hbm, primitive, speed)
        if blend_from is None or t >= t0 + BLEND_TIME:
            return rates
        w = float(blend_weight(t, t0, BLEND_TIME))
        return w * rates + (1.0 - w) * blend_start_rates(terms.Hbm, blend_from, speed)

    def degenerate(t, y, terms):
        return degenerate_margin(terms.Hbm, primitive)

    if degenerate(t0, y0, kin.terms(y0)) <= 0.0:
        return Reference(kin, np.array([t0]), y0[None, :], np.zeros((1, len(y0))),
                         "degenerate", f"the primitive is degenerate at t = {t0:.4g} s")
    events = [(degenerate, "degenerate", "the primitive's null direction degenerates")]
    limit = joint_limit_event(model, state.q, kin.na)
    if limit is not None:
        events.append(limit)
    return integrate_reference(kin, y0, law, t0, t1, knot_dt=knot_dt, rtol=rtol, atol=atol,
                               events=events, breakpoints=blend_breakpoints(t0, blend_from))


def blend_breakpoints(t0: float, blend_from: Primitive | None) -> list[float]:
    """Where a reference from ``t0`` (s) is not smooth: the end of its blend, if it has one.

    The blend's weight (:func:`blend_weight`) has a jump in its second derivative there.
    """
    return [] if blend_from is None else [t0 + BLEND_TIME]
