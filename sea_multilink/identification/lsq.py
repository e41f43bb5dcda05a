"""Linear least squares with bounds and the diagnostics every identification reports (Eq. 8).

ψ β = y is solved with ``scipy.optimize.lsq_linear`` (bounded: inertias, stiffness and
friction stay >= 0). Before the solve the data are checked for excitation: the columns of ψ
are scaled to unit norm and the condition number of the scaled matrix is computed (scaling
makes it independent of the parameters' units). The data are *undetermined* when

- the scaled condition number exceeds ``max_cond``, or
- a parameter's standard error, expressed as the torque it moves (se_i · ‖ψ_i‖ / ‖y‖,
  the share of the measured torque's norm that one standard error of β_i explains), exceeds
  ``max_rel_se``, or
- (for named physical parameters, not base combinations that may be zero) a parameter's
  standard error exceeds ``max_param_rel_se`` times its value: a small term, such as the
  link's viscous friction in a run that hardly moves, that the data do not pin down.

Then :class:`~sea_multilink.errors.IdentificationError` names the rule that failed with the
figures that decide it: the condition number when it is too large ("too little excitation",
with the combination along the weakest singular direction), else, for a well-conditioned
regressor, each undetermined parameter with its value, standard error, the share the rule
allows and the share of the torque its term carries, instead of returning a number for it.

Standard errors are those of the unconstrained linear fit, σ̂² (ψᵀψ)⁻¹ with
σ̂² = ‖r‖² / (N - p): valid where no bound is active; a parameter on its bound is flagged.
Low-pass filtered data have correlated residuals: ``samples_per_independent`` (for a
zero-phase filter at f_c and tick Ts, 1 / (2 f_c Ts)) inflates σ̂² accordingly.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import lsq_linear

from sea_multilink.errors import IdentificationError

FloatArray = NDArray[np.float64]

#: Default largest condition number of the column-scaled regressor.
DEFAULT_MAX_COND = 1.0e3
#: Default largest share of the torque norm one standard error of a parameter may move.
DEFAULT_MAX_REL_SE = 0.01
#: Default largest standard error of a physical parameter relative to its value.
DEFAULT_MAX_PARAM_REL_SE = 0.25


@dataclass(frozen=True)
class LinearFit:
    """Result of a bounded linear least-squares fit ψ β = y.

    Attributes:
        names: parameter names, (p,).
        value: β̂, (p,). std_error: standard errors of β̂, (p,).
        cond: condition number of the column-scaled ψ. n_samples: rows N.
        rms_residual: RMS of y - ψ β̂ [unit of y]. active_bounds: names on a bound.
    """

    names: tuple[str, ...]
    value: FloatArray
    std_error: FloatArray
    cond: float
    n_samples: int
    rms_residual: float
    active_bounds: tuple[str, ...]

    def as_dict(self) -> dict[str, float]:
        return {n: float(v) for n, v in zip(self.names, self.value, strict=True)}


def weakest_direction(psi: FloatArray, names: Sequence[str]) -> str:
    """The combination of (column-scaled) parameters along the smallest singular vector,
    as text such as ``0.71·J - 0.70·mgl_x`` (the part of β the data see least)."""
    norms = np.linalg.norm(psi, axis=0)
    norms[norms == 0] = 1.0
    _, _, vt = np.linalg.svd(psi / norms, full_matrices=False)
    v = vt[-1]
    order = np.argsort(-np.abs(v))
    terms = [f"{v[i]:+.2f}·{names[i]}" for i in order if abs(v[i]) >= 0.1]
    return " ".join(terms)


def check_excitation(
    psi: FloatArray,
    y: FloatArray,
    names: Sequence[str],
    *,
    what: str,
    max_cond: float = DEFAULT_MAX_COND,
    max_rel_se: float = DEFAULT_MAX_REL_SE,
    max_param_rel_se: float | None = None,
    samples_per_independent: float = 1.0,
) -> tuple[float, FloatArray]:
    """Condition number of the column-scaled ψ and the standard errors of the unconstrained
    fit; raise IdentificationError when the data leave parameters undetermined (see module)."""
    N, p = psi.shape
    if p >= N:
        raise IdentificationError(
            f"{what}: {N} usable samples for {p} parameters: condition number inf, "
            f"undetermined: {list(names)}; record a longer run with larger, faster motion"
        )
    norms = np.linalg.norm(psi, axis=0)
    zero = [names[i] for i in range(p) if norms[i] == 0]
    if zero:
        raise IdentificationError(
            f"{what}: the regressor's columns for {zero} are zero (condition number inf): the "
            "data do not move them; excite the joint (larger, faster, reversing motion)"
        )
    s = np.linalg.svd(psi / norms, compute_uv=False)
    cond = float(s[0] / s[-1]) if s[-1] > 0 else float("inf")
    beta, *_ = np.linalg.lstsq(psi, y, rcond=None)
    r = y - psi @ beta
    sigma2 = float(r @ r) / (N - p) * max(samples_per_independent, 1.0)
    cov = sigma2 * np.linalg.pinv(psi.T @ psi)
    se = np.sqrt(np.maximum(np.diag(cov), 0.0))
    y_norm = float(np.linalg.norm(y)) or 1.0
    share = se * norms / y_norm
    # the torque each term carries, as a share of the measured torque's RMS
    carried = np.abs(beta) * norms / y_norm
    loose = [
        f"{names[i]} (±{se[i]:.3g}: one standard error moves {100 * share[i]:.2g} % of the "
        f"torque's norm, allowed <= {100 * max_rel_se:g} %)"
        for i in range(p)
        if share[i] > max_rel_se
    ]
    if max_param_rel_se is not None:
        loose += [
            f"{names[i]} = {beta[i]:.3g} ± {se[i]:.3g} (the standard error is "
            f"{100 * se[i] / abs(beta[i]) if beta[i] != 0 else float('inf'):.3g} % of the "
            f"value, allowed <= {100 * max_param_rel_se:g} %; its term carries "
            f"{100 * carried[i]:.2g} % of the torque)"
            for i in range(p)
            if share[i] <= max_rel_se and se[i] > max_param_rel_se * abs(beta[i])
        ]
    if cond > max_cond:
        raise IdentificationError(
            f"{what}: too little excitation: condition number of the column-scaled regressor "
            f"{cond:.3g} (allowed <= {max_cond:g}); undetermined: "
            f"{', '.join(loose) if loose else 'none singly'}; weakest combination "
            f"{weakest_direction(psi, names)}. Record a longer run with larger, faster and "
            "reversing motion (sea-multilink excite)"
        )
    if loose:
        raise IdentificationError(
            f"{what}: the regressor is well conditioned (condition number {cond:.3g} of the "
            f"column-scaled regressor, allowed <= {max_cond:g}), but undetermined: "
            f"{', '.join(loose)}: the motion moves that term too little against the rest of "
            "the torque (friction, noise, the other terms); excite it more (faster reversals "
            "for an inertia) or record longer"
        )
    return cond, se


def bounded_fit(
    psi: FloatArray,
    y: FloatArray,
    names: Sequence[str],
    lower: Sequence[float],
    upper: Sequence[float] | None = None,
    *,
    what: str,
    max_cond: float = DEFAULT_MAX_COND,
    max_rel_se: float = DEFAULT_MAX_REL_SE,
    max_param_rel_se: float | None = DEFAULT_MAX_PARAM_REL_SE,
    samples_per_independent: float = 1.0,
) -> LinearFit:
    """Check the excitation, then solve min ‖ψ β - y‖ subject to lower <= β <= upper."""
    psi = np.asarray(psi, float)
    y = np.asarray(y, float)
    ok = np.all(np.isfinite(psi), axis=1) & np.isfinite(y)
    psi, y = psi[ok], y[ok]
    cond, se = check_excitation(
        psi,
        y,
        names,
        what=what,
        max_cond=max_cond,
        max_rel_se=max_rel_se,
        max_param_rel_se=max_param_rel_se,
        samples_per_independent=samples_per_independent,
    )
    lo = np.asarray(lower, float)
    hi = np.full(len(names), np.inf) if upper is None else np.asarray(upper, float)
    norms = np.linalg.norm(psi, axis=0)
    res = lsq_linear(psi / norms, y, bounds=(lo * norms, hi * norms), method="bvls")
    beta = res.x / norms
    r = y - psi @ beta
    active = tuple(
        names[i]
        for i in range(len(names))
        if np.isclose(beta[i], lo[i], atol=1e-12) or np.isclose(beta[i], hi[i], atol=1e-12)
    )
    return LinearFit(
        tuple(names),
        beta,
        se,
        cond,
        len(y),
        float(np.sqrt(np.mean(r**2))),
        active,
    )
