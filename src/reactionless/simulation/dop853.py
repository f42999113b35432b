"""DOP853: Hairer's explicit Runge-Kutta pair of orders 8(5,3) with 7th-order dense output.

The Butcher tables below are those of E. Hairer, S. P. Norsett and G. Wanner, *Solving
Ordinary Differential Equations I: Nonstiff Problems* (2nd ed., Springer 1993, Sec. II.10),
as printed in Hairer's Fortran code ``dop853.f`` (http://www.unige.ch/~hairer/software.html):
the same numbers scipy ships for ``solve_ivp(method="DOP853")``
(``tests/test_dop853.py`` checks that they equal scipy's to the last bit).

The method is split into the pieces every caller shares, each lane-wise: a state is an
array ``(..., d)``, a single system ``(d,)`` or ``L`` independent systems ("lanes")
``(L, d)``, each with its own time ``t``, step ``h`` and error ``(...)``; a single system is
one lane without the lane axis.

* :func:`initial_step`: the first step (Hairer, Norsett and Wanner, Sec. II.4);
* :func:`step`: the twelve stages of one step, the 8th-order solution and its derivative;
* :func:`error_norm`: the combined 5th/3rd-order error estimate;
* :func:`step_control`: accept or reject, and the next step size;
* :func:`dense_output` and :func:`interpolate`: the three extra stages, the coefficients
  of the 7th-order interpolant and its values inside a step;
* :func:`event_root`: where an event function of ``(t, y)`` crosses zero inside a step.

The integration loops are :func:`reactionless.simulation.integrators.integrate` (one
system: terminal events, breakpoints) and
:func:`reactionless.simulation.lanes.integrate_lanes` (many lanes side by side); both
take the steps ``solve_ivp(method="DOP853")`` takes.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from scipy.optimize import brentq

#: Stages of one step; the 13th evaluation (at the step's end) is the next step's first.
N_STAGES = 12
#: Stages with the three of the dense output.
N_STAGES_EXTENDED = 16
#: Degree of the dense output polynomial.
INTERPOLATOR_POWER = 7
#: Order of the embedded error estimator (the step size scales as error ** (-1 / 8)).
ERROR_ORDER = 7
#: Step-size control: safety factor and the bounds of one step's change.
SAFETY, MIN_FACTOR, MAX_FACTOR = 0.9, 0.2, 10.0
ERROR_EXPONENT = -1.0 / (ERROR_ORDER + 1)
EPS = np.finfo(float).eps

#: Nodes c_i of the 16 stages (12 of the step, 1 at the step's end, 3 of the dense output).
C = np.array([0.0, 0.526001519587677318785587544488e-01, 0.789002279381515978178381316732e-01,
    0.118350341907227396726757197510, 0.281649658092772603273242802490,
    0.333333333333333333333333333333, 0.25, 0.307692307692307692307692307692,
    0.651282051282051282051282051282, 0.6, 0.857142857142857142857142857142, 1.0, 1.0, 0.1, 0.2,
    0.777777777777777777777777777778])

#: Coefficients a_ij, row i a dict {j: a_ij} of the non-zero entries (i = 1..15).
_A_ROWS = {
    1: {0: 5.26001519587677318785587544488e-2},
    2: {0: 1.97250569845378994544595329183e-2, 1: 5.91751709536136983633785987549e-2},
    3: {0: 2.95875854768068491816892993775e-2, 2: 8.87627564304205475450678981324e-2},
    4: {0: 2.41365134159266685502369798665e-1, 2: -8.84549479328286085344864962717e-1,
        3: 9.24834003261792003115737966543e-1},
    5: {0: 3.7037037037037037037037037037e-2, 3: 1.70828608729473871279604482173e-1,
        4: 1.25467687566822425016691814123e-1},
    6: {0: 3.7109375e-2, 3: 1.70252211019544039314978060272e-1,
        4: 6.02165389804559606850219397283e-2, 5: -1.7578125e-2},
    7: {0: 3.70920001185047927108779319836e-2, 3: 1.70383925712239993810214054705e-1,
        4: 1.07262030446373284651809199168e-1, 5: -1.53194377486244017527936158236e-2,
        6: 8.27378916381402288758473766002e-3},
    8: {0: 6.24110958716075717114429577812e-1, 3: -3.36089262944694129406857109825,
        4: -8.68219346841726006818189891453e-1, 5: 2.75920996994467083049415600797e1,
        6: 2.01540675504778934086186788979e1, 7: -4.34898841810699588477366255144e1},
    9: {0: 4.77662536438264365890433908527e-1, 3: -2.48811461997166764192642586468,
        4: -5.90290826836842996371446475743e-1, 5: 2.12300514481811942347288949897e1,
        6: 1.52792336328824235832596922938e1, 7: -3.32882109689848629194453265587e1,
        8: -2.03312017085086261358222928593e-2},
    10: {0: -9.3714243008598732571704021658e-1, 3: 5.18637242884406370830023853209,
        4: 1.09143734899672957818500254654, 5: -8.14978701074692612513997267357,
        6: -1.85200656599969598641566180701e1, 7: 2.27394870993505042818970056734e1,
        8: 2.49360555267965238987089396762, 9: -3.0467644718982195003823669022},
    11: {0: 2.27331014751653820792359768449, 3: -1.05344954667372501984066689879e1,
        4: -2.00087205822486249909675718444, 5: -1.79589318631187989172765950534e1,
        6: 2.79488845294199600508499808837e1, 7: -2.85899827713502369474065508674,
        8: -8.87285693353062954433549289258, 9: 1.23605671757943030647266201528e1,
        10: 6.43392746015763530355970484046e-1},
    12: {0: 5.42937341165687622380535766363e-2, 5: 4.45031289275240888144113950566,
        6: 1.89151789931450038304281599044, 7: -5.8012039600105847814672114227,
        8: 3.1116436695781989440891606237e-1, 9: -1.52160949662516078556178806805e-1,
        10: 2.01365400804030348374776537501e-1, 11: 4.47106157277725905176885569043e-2},
    13: {0: 5.61675022830479523392909219681e-2, 6: 2.53500210216624811088794765333e-1,
        7: -2.46239037470802489917441475441e-1, 8: -1.24191423263816360469010140626e-1,
        9: 1.5329179827876569731206322685e-1, 10: 8.20105229563468988491666602057e-3,
        11: 7.56789766054569976138603589584e-3, 12: -8.298e-3},
    14: {0: 3.18346481635021405060768473261e-2, 5: 2.83009096723667755288322961402e-2,
        6: 5.35419883074385676223797384372e-2, 7: -5.49237485713909884646569340306e-2,
        10: -1.08347328697249322858509316994e-4, 11: 3.82571090835658412954920192323e-4,
        12: -3.40465008687404560802977114492e-4, 13: 1.41312443674632500278074618366e-1},
    15: {0: -4.28896301583791923408573538692e-1, 5: -4.69762141536116384314449447206,
        6: 7.68342119606259904184240953878, 7: 4.06898981839711007970213554331,
        8: 3.56727187455281109270669543021e-1, 12: -1.39902416515901462129418009734e-3,
        13: 2.9475147891527723389556272149, 14: -9.15095847217987001081870187138},
}

#: dop853.f's bhh1, bhh2, bhh3: the 3rd-order weights are ``b - bhh``.
_E3_SUBTRACT = {0: 0.244094488188976377952755905512, 8: 0.733846688281611857341361741547,
    11: 0.220588235294117647058823529412e-1}
#: The non-zero weights of the 5th-order error estimate.
_E5 = {0: 0.1312004499419488073250102996e-1, 5: -0.1225156446376204440720569753e+1,
    6: -0.4957589496572501915214079952, 7: 0.1664377182454986536961530415e+1,
    8: -0.3503288487499736816886487290, 9: 0.3341791187130174790297318841,
    10: 0.8192320648511571246570742613e-1, 11: -0.2235530786388629525884427845e-1}
#: The non-zero dense output coefficients: rows of ``F[3:7]`` in :func:`dense_output`.
_D = {
    0: {0: -0.84289382761090128651353491142e+1, 5: 0.56671495351937776962531783590,
        6: -0.30689499459498916912797304727e+1, 7: 0.23846676565120698287728149680e+1,
        8: 0.21170345824450282767155149946e+1, 9: -0.87139158377797299206789907490,
        10: 0.22404374302607882758541771650e+1, 11: 0.63157877876946881815570249290,
        12: -0.88990336451333310820698117400e-1, 13: 0.18148505520854727256656404962e+2,
        14: -0.91946323924783554000451984436e+1, 15: -0.44360363875948939664310572000e+1},
    1: {0: 0.10427508642579134603413151009e+2, 5: 0.24228349177525818288430175319e+3,
        6: 0.16520045171727028198505394887e+3, 7: -0.37454675472269020279518312152e+3,
        8: -0.22113666853125306036270938578e+2, 9: 0.77334326684722638389603898808e+1,
        10: -0.30674084731089398182061213626e+2, 11: -0.93321305264302278729567221706e+1,
        12: 0.15697238121770843886131091075e+2, 13: -0.31139403219565177677282850411e+2,
        14: -0.93529243588444783865713862664e+1, 15: 0.35816841486394083752465898540e+2},
    2: {0: 0.19985053242002433820987653617e+2, 5: -0.38703730874935176555105901742e+3,
        6: -0.18917813819516756882830838328e+3, 7: 0.52780815920542364900561016686e+3,
        8: -0.11573902539959630126141871134e+2, 9: 0.68812326946963000169666922661e+1,
        10: -0.10006050966910838403183860980e+1, 11: 0.77771377980534432092869265740,
        12: -0.27782057523535084065932004339e+1, 13: -0.60196695231264120758267380846e+2,
        14: 0.84320405506677161018159903784e+2, 15: 0.11992291136182789328035130030e+2},
    3: {0: -0.25693933462703749003312586129e+2, 5: -0.15418974869023643374053993627e+3,
        6: -0.23152937917604549567536039109e+3, 7: 0.35763911791061412378285349910e+3,
        8: 0.93405324183624310003907691704e+2, 9: -0.37458323136451633156875139351e+2,
        10: 0.10409964950896230045147246184e+3, 11: 0.29840293426660503123344363579e+2,
        12: -0.43533456590011143754432175058e+2, 13: 0.96324553959188282948394950600e+2,
        14: -0.39177261675615439165231486172e+2, 15: -0.14972683625798562581422125276e+3},
}


def _dense(rows: dict, shape: tuple[int, int]) -> np.ndarray:
    """The array ``shape`` of the non-zero entries ``{i: {j: value}}``, zero elsewhere."""
    out = np.zeros(shape)
    for i, row in rows.items():
        out[i, list(row)] = list(row.values())
    return out


A = _dense(_A_ROWS, (N_STAGES_EXTENDED, N_STAGES_EXTENDED))
#: Weights b_i of the 8th-order solution (the 13th row of ``A``).
B = A[N_STAGES, :N_STAGES].copy()
#: Weights of the 3rd-order error estimate (13,): ``b - bhh`` (dop853.f's ``bhh1..3``).
E3 = np.append(B, 0.0) - _dense({0: _E3_SUBTRACT}, (1, N_STAGES + 1))[0]
#: Weights of the 5th-order error estimate (13,).
E5 = _dense({0: _E5}, (1, N_STAGES + 1))[0]
#: Dense output weights (4, 16): ``F[3:7]`` of :func:`dense_output`.
D = _dense(_D, (INTERPOLATOR_POWER - 3, N_STAGES_EXTENDED))

#: Row ``s`` of ``A`` up to the diagonal, contiguous, for the stages s = 1..11 of a step.
_STAGE_ROWS = [np.ascontiguousarray(A[s, :s]) for s in range(1, N_STAGES)]
_STAGE_NODES = C[1:N_STAGES].tolist()
#: The same for the dense output's stages s = 13..15.
_EXTRA_ROWS = [np.ascontiguousarray(A[s, :s]) for s in range(N_STAGES + 1, N_STAGES_EXTENDED)]
_EXTRA_NODES = C[N_STAGES + 1 : N_STAGES_EXTENDED].tolist()

#: ``fun(t, y) -> ydot``: times (...) s and states (..., d) of the lanes, derivatives (..., d).
Fun = Callable[[np.ndarray, np.ndarray], np.ndarray]


def _norm(x: np.ndarray) -> np.ndarray:
    """Euclidean norm over the last axis (...,), for one system rounded as ``np.linalg.norm``.

    (The dot product of one system rounds as ``solve_ivp``'s norms do, so a lone run takes
    scipy's steps to the last bit.)
    """
    return np.sqrt(x.dot(x) if x.ndim == 1 else np.einsum("...j,...j->...", x, x))


def _rms(x: np.ndarray) -> np.ndarray:
    """Root mean square over the last axis (...,)."""
    return _norm(x) / x.shape[-1] ** 0.5


def _flat(K: np.ndarray) -> np.ndarray:
    """Stages (16, ..., d) as a (16, D) view: each stage sum is then one dot product."""
    return K if K.ndim == 2 else K.reshape(N_STAGES_EXTENDED, -1)


def _like(v: np.ndarray, y: np.ndarray) -> np.ndarray:
    """A flat (D,) result in the lane shape of ``y`` (..., d)."""
    return v if y.ndim == 1 else v.reshape(y.shape)


def _column(h):
    """A step (...) as a column that broadcasts against states (..., d)."""
    return np.asarray(h)[..., None]


def smallest_step(t) -> np.ndarray:
    """Smallest step (...) s allowed at time ``t`` (...): ten times the spacing of numbers."""
    return 10.0 * np.abs(np.nextafter(t, np.inf) - t)


def clamp_step(h, min_step, max_step) -> np.ndarray:
    """A new step (...) s: ``h`` above ``max_step`` is ``max_step``, else at least ``min_step``."""
    return np.where(h > max_step, max_step, np.maximum(h, min_step))


def initial_step(fun: Fun, t0, y0: np.ndarray, f0: np.ndarray, t_end: float, *,
                 rtol: float, atol: float, max_step: float) -> np.ndarray:
    """First step size (...) s: the rule of Hairer, Norsett and Wanner (Sec. II.4).

    The rule of scipy's ``select_initial_step``, lane by lane: an explicit Euler step of
    ``0.01 ||y0|| / ||f0||`` (weighted RMS norms), then the step at which the error
    estimate of order :data:`ERROR_ORDER` would be 0.01, no more than 100 times the first
    guess, the interval or ``max_step``. One extra evaluation of ``fun``.

    Parameters
    ----------
    fun : callable
        ``fun(t, y) -> ydot`` of the lanes.
    t0 : float or ndarray (...)
        Start time, s.
    y0, f0 : ndarray (..., d)
        Start states and their derivatives.
    t_end : float
        End of the interval, s (after ``t0``).
    rtol, atol, max_step : float
        Tolerances and the largest step, s.
    """
    interval = t_end - t0
    scale = atol + np.abs(y0) * rtol
    d0 = _rms(y0 / scale)
    d1 = _rms(f0 / scale)
    small = (d0 < 1e-5) | (d1 < 1e-5)
    h0 = np.minimum(np.where(small, 1e-6, 0.01 * d0 / np.where(small, 1.0, d1)), interval)
    f1 = fun(t0 + h0, y0 + _column(h0) * f0)
    d2 = _rms((f1 - f0) / scale) / h0
    flat = (d1 <= 1e-15) & (d2 <= 1e-15)
    h1 = np.where(flat, np.maximum(1e-6, h0 * 1e-3),
                  (0.01 / np.maximum(np.maximum(d1, d2), 1e-300)) ** (1.0 / (ERROR_ORDER + 1)))
    return np.minimum(np.minimum(100.0 * h0, h1), np.minimum(interval, max_step))


def step(fun: Fun, t, y: np.ndarray, h, t_new, K: np.ndarray
         ) -> tuple[np.ndarray, np.ndarray]:
    """One step of the 8th-order solution from ``t`` to ``t_new = t + h``.

    Parameters
    ----------
    fun : callable
        ``fun(t, y) -> ydot`` of the lanes.
    t, h, t_new : float or ndarray (...)
        Step start, size and end, s (``t_new`` given apart from ``t + h``: a step that ends
        at the end of the interval ends there exactly).
    y : ndarray (..., d)
        States at ``t``.
    K : ndarray (16, ..., d), C-contiguous
        Stage derivatives: ``K[0] = fun(t, y)`` on entry; stages 1..12 are written
        (``K[12]`` is the derivative at the step's end).

    Returns
    -------
    y_new, f_new : ndarray (..., d)
        States at ``t_new`` and their derivatives.
    """
    flat = _flat(K)
    hcol = _column(h)
    for s, (a, c) in enumerate(zip(_STAGE_ROWS, _STAGE_NODES, strict=True), start=1):
        stage = _like(np.dot(a, flat[:s]), y)  # a fresh array: safe to scale in place
        stage *= hcol
        stage += y
        K[s] = fun(t + c * h, stage)
    y_new = y + hcol * _like(np.dot(B, flat[:N_STAGES]), y)
    f_new = fun(t_new, y_new)
    K[N_STAGES] = f_new
    return y_new, f_new


def error_norm(K: np.ndarray, y: np.ndarray, y_new: np.ndarray, h, *, rtol: float,
               atol: float) -> np.ndarray:
    """The step's error (...) relative to the tolerance: accepted below 1.

    Hairer's combined estimate: with ``e5``, ``e3`` the 5th- and 3rd-order error
    estimates weighted by ``atol + max(|y|, |y_new|) rtol``,
    ``|h| ||e5||^2 / sqrt(d (||e5||^2 + 0.01 ||e3||^2))``.

    Parameters
    ----------
    K : ndarray (16, ..., d)
        Stage derivatives of the step (:func:`step`).
    y, y_new : ndarray (..., d)
        States at the step's start and end.
    h : float or ndarray (...)
        Step size, s (positive).
    """
    flat = _flat(K)[: N_STAGES + 1]
    scale = atol + np.maximum(np.abs(y), np.abs(y_new)) * rtol
    e5 = _like(np.dot(E5, flat), y) / scale
    e3 = _like(np.dot(E3, flat), y) / scale
    g5, g3 = _norm(e5) ** 2, _norm(e3) ** 2
    denominator = np.sqrt((g5 + 0.01 * g3) * y.shape[-1])
    # A positive g5 makes the denominator > 1e-162: the bound only turns 0 / 0 into 0.
    return h * g5 / np.maximum(denominator, 1e-300)


def step_control(h, error, rejected) -> tuple[np.ndarray, np.ndarray]:
    """Accept or reject a step and size the next one.

    Parameters
    ----------
    h : float or ndarray (...)
        Size of the step just tried, s.
    error : ndarray (...)
        Its :func:`error_norm`.
    rejected : bool or ndarray of bool (...)
        Whether the step was a retry after a rejection: then an accepted step does not
        grow the next one.

    Returns
    -------
    h_next : ndarray (...)
        ``h`` times ``SAFETY error^(-1/8)``, bounded to [0.2, 10] (to [0.2, 1] after a
        rejection); 10 for a zero error. The next step of an accepted lane, the retry of a
        rejected one.
    accepted : ndarray of bool (...)
        ``error < 1``.
    """
    # Below (MAX_FACTOR / SAFETY) ** -8 (4e-9) the factor is MAX_FACTOR: a zero error too.
    factor = SAFETY * np.maximum(error, 1e-300) ** ERROR_EXPONENT
    # An accepted step has factor > SAFETY (so above MIN_FACTOR), a rejected one
    # factor <= SAFETY (below either upper bound): one clamp serves both.
    upper = MAX_FACTOR - (MAX_FACTOR - 1.0) * rejected
    # fmax: a NaN error shrinks the step by MIN_FACTOR (as solve_ivp).
    return h * np.minimum(upper, np.fmax(MIN_FACTOR, factor)), error < 1.0


def dense_output(fun: Fun, t, y: np.ndarray, h, y_new: np.ndarray, f_new: np.ndarray,
                 K: np.ndarray) -> np.ndarray:
    """Coefficients (7, ..., d) of the step's 7th-order interpolant (:func:`interpolate`).

    Evaluates the three extra stages (``K[13:16]`` are written: three evaluations of
    ``fun``).

    Parameters
    ----------
    fun : callable
        ``fun(t, y) -> ydot`` of the lanes.
    t, h : float or ndarray (...)
        Step start and size, s.
    y, y_new, f_new : ndarray (..., d)
        States at the start and end of the step and the derivative at its end.
    K : ndarray (16, ..., d), C-contiguous
        Stage derivatives of the step (:func:`step`).
    """
    flat = _flat(K)
    hcol = _column(h)
    for s, (a, c) in enumerate(zip(_EXTRA_ROWS, _EXTRA_NODES, strict=True), start=N_STAGES + 1):
        K[s] = fun(t + c * h, y + _like(np.dot(a, flat[:s]), y) * hcol)
    delta = y_new - y
    F = np.empty((INTERPOLATOR_POWER, *y.shape))
    F[0] = delta
    F[1] = hcol * K[0] - delta
    F[2] = 2.0 * delta - hcol * (f_new + K[0])
    F[3:] = hcol * np.dot(D, flat).reshape(INTERPOLATOR_POWER - 3, *y.shape)
    return F


def interpolate(F: np.ndarray, y: np.ndarray, x) -> np.ndarray:
    """Dense output at fractions ``x`` of a step: states (..., d).

    Parameters
    ----------
    F : ndarray (7, ..., d)
        Interpolant coefficients (:func:`dense_output`).
    y : ndarray (..., d)
        States at the step's start.
    x : float or ndarray
        ``(t - t_start) / h``, broadcastable against the lane axes of ``y`` (for one
        system, an array (S,) gives S states (S, d)).
    """
    xcol = _column(x)
    out = F[-1] * xcol
    for i, coefficient in enumerate(F[-2::-1], start=1):
        out += coefficient
        out *= xcol if i % 2 == 0 else 1.0 - xcol
    return out + y


def event_root(event: Callable[[float, np.ndarray], float], t: float, t_new: float,
               F: np.ndarray, y: np.ndarray, h: float) -> float:
    """Time (s) in [t, t_new] where ``event(t, y)`` crosses zero on one system's step.

    Brent's method on the dense output, to 4 machine epsilons (as ``solve_ivp``).

    Parameters
    ----------
    event : callable
        ``(t, y) -> float``, of opposite signs (or zero) at the step's ends.
    t, t_new, h : float
        Step start, end and size, s.
    F : ndarray (7, d)
        Interpolant coefficients of the step (:func:`dense_output`).
    y : ndarray (d,)
        State at ``t``.
    """
    return brentq(lambda tt: event(tt, interpolate(F, y, (tt - t) / h)), t, t_new,
                  xtol=4 * EPS, rtol=4 * EPS)
