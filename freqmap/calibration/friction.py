"""Lift-cylinder friction from a log of a known load (issue 25): the ``[friction]`` figures of a variant.

The payload estimate (:mod:`freqmap.runtime.payload_motion`) balances the moment about the lift pin J1::

    (F_hyd - F_mu(v)) a(X) - M_booms(q, qd, qdd) = m_tip phi,     F_mu(v) = c v + F_C tanh(v / v_s)

With the tip mass known (a log of a known load, e.g. the empty grapple, ``tip_mass_kg`` per sample or one
value), the residual of the frictionless balance is linear in the two friction figures::

    r_k = F_hyd a - M_booms - m phi  =  a (c v + F_C tanh(v / v_s))

so c and F_C follow from one linear least-squares fit over the samples in motion (|v| >= ``min_rate_m_s``),
with the same filters the estimator runs (strokes, force and their rates through one state-variable filter).
The structure's vibration, which the rigid-body balance does not explain, is noise to this fit: standard
errors are reported with the residuals taken as correlated over half a period of ``lowest_mode_hz``, as the
estimator's noise model does. Write the result into the variant's ``[friction]`` section with its source.
"""

from __future__ import annotations

import math

import numpy as np

from freqmap.errors import ValidationError
from freqmap.runtime.payload import StrokeDifferentiator
from freqmap.runtime.payload_motion import DERIVATIVE_CUTOFF_HZ, LiftFriction, MotionPayloadEstimator
from freqmap.variants import CraneVariant

__all__ = ["LOG_COLUMNS", "identify_lift_friction"]

#: Columns a log must have (SI units); ``extension_m`` and ``tip_mass_kg`` may be given as scalars instead.
LOG_COLUMNS = ("lift_stroke_m", "jib_stroke_m", "lift_pressure_a_pa", "lift_pressure_b_pa")


def _column(log, name: str, n: int | None, default=None) -> np.ndarray:
    if name in log:
        v = np.asarray(log[name], dtype=float)
    elif default is not None:
        v = np.asarray(default, dtype=float)
    else:
        raise ValidationError(f"friction log: column '{name}' is missing (need {', '.join(LOG_COLUMNS)})")
    v = np.broadcast_to(v, (n,)) if n is not None and v.ndim == 0 else v
    if not np.all(np.isfinite(v)):
        raise ValidationError(f"friction log: column '{name}' has non-finite values")
    return v


def identify_lift_friction(crane: CraneVariant, log, sample_time_s: float, tip_mass_kg: float | None = None,
                           velocity_scale_m_s: float | None = None, min_rate_m_s: float = 0.005,
                           lowest_mode_hz: float = 1.0, derivative_cutoff_hz: float = DERIVATIVE_CUTOFF_HZ["motion"],
                           settle_s: float = 1.0) -> dict:
    """Fit the lift cylinder's viscous and Coulomb friction to a log of a known tip mass.

    Parameters
    ----------
    crane : CraneVariant
        The crane (geometry, masses, inertias, lift-cylinder areas).
    log : mapping of column -> array
        Samples at ``sample_time_s``: :data:`LOG_COLUMNS` [m, Pa], optionally ``extension_m`` [m] and
        ``tip_mass_kg`` [kg] (a DataFrame works).
    sample_time_s : float
        Sample time of the log [s].
    tip_mass_kg : float, optional
        Known total tip mass [kg] when the log has no ``tip_mass_kg`` column.
    velocity_scale_m_s : float, optional
        v_s of the Coulomb term [m/s]; default the variant's (``[friction]``) or 2 mm/s.
    min_rate_m_s : float, default 0.005
        Samples with a slower filtered stroke rate [m/s] do not enter the fit (no friction information).
    lowest_mode_hz : float, default 1.0
        Lowest structural frequency [Hz]: residuals are taken as correlated over half its period.
    derivative_cutoff_hz : float, default 2.0
        The estimator's filter cut-off [Hz]: the motion estimator's default
        (:data:`freqmap.runtime.payload_motion.DERIVATIVE_CUTOFF_HZ`), so the friction is fitted through the
        filters it is used with (:class:`MotionPayloadEstimator`).
    settle_s : float, default 1.0
        The first samples [s] do not enter the fit: the filters start at rest, a log may start in motion.

    Returns
    -------
    dict
        ``lift_viscous_n_s_m``, ``lift_coulomb_n`` with ``*_std`` standard errors, ``n_samples`` (in the fit),
        ``rms_residual_n`` (per unit moment arm) and ``velocity_scale_m_s``.

    Raises
    ------
    ValidationError
        A missing or non-finite column, no known mass, or too few samples in motion (both directions needed
        to tell the Coulomb term from an offset).
    """
    n = len(np.asarray(log[LOG_COLUMNS[0]])) if LOG_COLUMNS[0] in log else 0
    x, y, pa, pb = (_column(log, c, None) for c in LOG_COLUMNS)
    s_e = _column(log, "extension_m", n, 0.0)
    if "tip_mass_kg" in log:
        m = _column(log, "tip_mass_kg", n)
    elif tip_mass_kg is not None:
        m = np.full(n, float(tip_mass_kg))
    else:
        raise ValidationError("friction log: the tip mass must be known (a tip_mass_kg column or tip_mass_kg=)")
    fr = getattr(crane, "friction", None)
    vs = float(velocity_scale_m_s if velocity_scale_m_s is not None
               else (fr.lift_velocity_scale_m_s if fr is not None else 0.002))
    est = MotionPayloadEstimator(crane, sample_time_s, friction=LiftFriction(0.0, 0.0, vs),
                                 derivative_cutoff_hz=derivative_cutoff_hz)
    # the Coulomb term's sign from the raw stroke rate, through the filter the force goes through (the force
    # carries H[F_C tanh(v / v_s)], not F_C tanh(H[v] / v_s): they differ at every reversal)
    sign_f = StrokeDifferentiator(sample_time_s, derivative_cutoff_hz)
    coulomb = np.tanh(np.gradient(x, sample_time_s) / vs)
    rows = np.empty((n, 4))
    for k in range(n):
        yk, phi, _z = est.regressor(float(x[k]), float(y[k]), float(s_e[k]), float(pa[k]), float(pb[k]))
        rows[k] = (yk - m[k] * phi, est.arm_m, est.stroke_rate_m_s, sign_f.step(float(coulomb[k]))[0])
    r, arm, v, sgn = rows.T
    use = np.isfinite(r) & (np.abs(v) >= min_rate_m_s)
    use[: int(round(settle_s / sample_time_s))] = False  # the filters start at rest: a log may not
    if use.sum() < 20 or not (np.any(v[use] > 0) and np.any(v[use] < 0)):
        raise ValidationError(f"friction log: {int(use.sum())} samples move faster than {min_rate_m_s} m/s, in "
                              f"{'both directions' if use.any() else 'no direction'}; the fit needs at least 20, "
                              "extending and retracting")
    a = np.column_stack([arm[use] * v[use], arm[use] * sgn[use]])
    sol, *_ = np.linalg.lstsq(a, r[use], rcond=None)
    res = r[use] - a @ sol
    n_c = max(1.0, 1.0 / (2.0 * lowest_mode_hz * sample_time_s))
    cov = np.linalg.inv(a.T @ a) * float(res @ res) / max(1, use.sum() - 2) * n_c
    return {"lift_viscous_n_s_m": float(sol[0]), "lift_coulomb_n": float(sol[1]),
            "lift_viscous_n_s_m_std": math.sqrt(cov[0, 0]), "lift_coulomb_n_std": math.sqrt(cov[1, 1]),
            "n_samples": int(use.sum()), "rms_residual_n": float(np.sqrt(np.mean((res / arm[use]) ** 2))),
            "velocity_scale_m_s": vs}
