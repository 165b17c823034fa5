"""How good a fit is, and what is wrong with it: χ²_red, parameter errors, fitted lengths in range.

A report shows every fit it finds (a run's Janssen fit of σw(z), a study's fit, the report's own
Beverloo fit) with these flags, so that a bad fit never passes without a word:

* **χ²_red too large.** A weighted fit (1-σ errors given) is flagged when χ²_red exceeds the
  99 % quantile of χ²_ν/ν for its ν = n − p degrees of freedom: a correct model with correct
  errors passes 99 times out of 100. An unweighted fit has χ²_red in the data's unit², which
  cannot be compared with 1: it is flagged when its RMS residual sqrt(χ²_red) exceeds
  :data:`MAX_RELATIVE_RMS` of the fit's own scale (e.g. σ_sat for Janssen).
* **A parameter not determined:** 1-σ error above :data:`MAX_RELATIVE_STDERR` of its value, or
  not finite.
* **A fitted length outside the data range:** Janssen's λ beyond the fill height (the
  exponential never saturates inside the column: any λ fits), the saturation height H0 beyond
  the largest fill height, Beverloo's empty annulus k d not inside (0, D_min).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Optional

from scipy.stats import chi2 as chi2_distribution

from orchestrator.report.records import RunRecord, StudyRecord
from orchestrator.scene import SiloGeometry
from orchestrator.theory.silo import hydraulic_diameter

#: 1-σ error beyond which a parameter counts as not determined by the data (relative)
MAX_RELATIVE_STDERR = 0.5
#: RMS residual of an unweighted fit beyond which it does not describe the data (relative to its scale)
MAX_RELATIVE_RMS = 0.1
#: quantile of χ²_ν/ν above which a weighted fit is rejected
CHI2_QUANTILE = 0.99


@dataclass
class FitQuality:
    """One fit, its quality and what is wrong with it (``flags`` empty: nothing)."""

    source: str
    law: str
    params: dict[str, float]
    stderr: dict[str, float]
    units: dict[str, str]
    chi2_reduced: Optional[float]
    weighted: bool
    n_points: Optional[int]
    flags: list[str] = field(default_factory=list)

    @property
    def flagged(self) -> bool:
        return bool(self.flags)


def chi2_flag(chi2_reduced: Optional[float], n_points: Optional[int], n_params: int, weighted: bool,
              scale: Optional[float] = None) -> Optional[str]:
    """Why χ²_red rejects the fit (see the module text), or None.

    Parameters
    ----------
    chi2_reduced : float or None
        Σ(r/σ)²/(n − p), or Σr²/(n − p) unweighted [data unit²].
    n_points : int or None
        Points fitted (unknown: ν taken as 1, the most lenient quantile).
    n_params : int
        Parameters fitted.
    weighted : bool
        Whether 1-σ errors weighted the fit.
    scale : float, optional
        Typical size of the data [data unit], for an unweighted fit.

    Returns
    -------
    str or None
        The flag text.
    """
    if chi2_reduced is None:
        return None
    if not math.isfinite(chi2_reduced):
        return f"χ²_red = {chi2_reduced}: the fit failed"
    if weighted:
        dof = max(1, (n_points or n_params + 1) - n_params)
        limit = float(chi2_distribution.ppf(CHI2_QUANTILE, dof) / dof)
        if chi2_reduced > limit:
            return (f"χ²_red = {chi2_reduced:.3g} > {limit:.3g} (99 % quantile for ν = {dof}): "
                    "the law does not describe these points within their errors")
        return None
    if scale:
        rms = math.sqrt(chi2_reduced)
        if rms > MAX_RELATIVE_RMS * abs(scale):
            return (f"χ²_red = {chi2_reduced:.3g} (unweighted): RMS residual {rms:.3g} is "
                    f"{rms / abs(scale):.0%} of the fitted scale {abs(scale):.3g}")
    return None


def stderr_flags(params: dict[str, float], stderr: dict[str, float]) -> list[str]:
    """Flags for parameters whose 1-σ error is not finite or above :data:`MAX_RELATIVE_STDERR`."""
    flags = []
    for name, value in params.items():
        error = stderr.get(name)
        if error is None:
            continue
        if not math.isfinite(error):
            flags.append(f"{name}: no error estimate (the data do not constrain it)")
        elif value != 0 and error > MAX_RELATIVE_STDERR * abs(value):
            flags.append(f"{name} = {value:.3g} ± {error:.2g}: error above "
                         f"{MAX_RELATIVE_STDERR:.0%} of the value")
    return flags


def range_flag(name: str, value: float, low: float, high: float, meaning: str) -> Optional[str]:
    """A flag when the fitted length ``value`` is outside [low, high] (``meaning`` says why it matters)."""
    if low <= value <= high:
        return None
    return f"{name} = {value:.3g} outside the data range [{low:.3g}, {high:.3g}]: {meaning}"


def beverloo_annulus_flag(k: float, d: float, smallest_orifice: float) -> Optional[str]:
    """A flag when Beverloo's empty annulus k d [m] is not inside (0, D_min) (thesis 3.16)."""
    return range_flag("k d", k * d, 0.0, smallest_orifice,
                      "the empty annulus must be thinner than the smallest orifice run")


def janssen_wall_fit(record: RunRecord) -> Optional[FitQuality]:
    """The Janssen fit of σw(z) a LIGGGHTS silo run made (thesis 3.1-3.4), None if it made none."""
    m = record.metrics
    lam, sigma_sat = record.number("janssen_length_m"), record.number("janssen_sigma_sat_pa")
    if "janssen_fit_error" in m:
        return FitQuality(record.label, "Janssen σw(z)", {}, {}, {}, None, False, None,
                          [f"the fit failed: {m['janssen_fit_error']}"])
    if lam is None or sigma_sat is None:
        return None
    params = {"sigma_sat": sigma_sat, "lambda": lam}
    stderr = {"sigma_sat": record.number("janssen_sigma_sat_stderr_pa") or math.nan,
              "lambda": record.number("janssen_length_stderr_m") or math.nan}
    chi2 = record.number("janssen_fit_chi2_reduced")
    quality = FitQuality(record.label, "Janssen σw(z)", params, stderr, {"sigma_sat": "Pa", "lambda": "m"},
                         chi2, False, None)
    quality.flags += [f for f in [chi2_flag(chi2, None, 2, False, sigma_sat)] if f]
    quality.flags += stderr_flags(params, stderr)
    height = record.number("janssen_fill_height_m")
    if height is not None:
        flag = range_flag("λ", lam, 0.0, height, "beyond the fill height the column never saturates, "
                          "so the data cannot fix λ (nor K, µw from it)")
        quality.flags += [flag] if flag else []
    return quality


def study_fit(study: StudyRecord, records: list[RunRecord]) -> Optional[FitQuality]:
    """The fit ``study.json`` holds (orchestrator.study.fits), flagged; None without one."""
    fit = study.fit
    if not fit:
        return None
    law = str(fit.get("law"))
    if "error" in fit:
        return FitQuality(study.name, law, {}, {}, {}, None, False, None, [f"no fit: {fit['error']}"])
    params = {k: float(v) for k, v in fit.get("params", {}).items()}
    stderr = {k: float(v) if v is not None else math.nan for k, v in fit.get("stderr", {}).items()}
    weighted = bool(fit.get("absolute_sigma"))
    units = {"beverloo": {"C": "1", "k": "1"}, "janssen": {"Q0": "grains/s", "H0": "m"},
             "linear_q_phi": {"slope": "grains/s", "intercept": "grains/s"}}.get(law, {})
    scale = params.get("Q0") or params.get("intercept")
    quality = FitQuality(study.name, law, params, stderr, units, fit.get("chi2_reduced"), weighted,
                         fit.get("n_points"))
    quality.flags += [f for f in [chi2_flag(quality.chi2_reduced, quality.n_points, len(params),
                                            weighted, scale)] if f]
    quality.flags += stderr_flags(params, stderr)
    if law == "janssen" and "H0" in params:
        heights = [r.scene.geometry.fill_height for r in study.members(records)
                   if getattr(r.scene.geometry, "fill_height", None)]
        if heights:
            flag = range_flag("H0", params["H0"], 0.0, max(heights),
                              "the flow rate does not saturate within the fill heights run")
            quality.flags += [flag] if flag else []
    silos = [r for r in study.members(records) if isinstance(r.scene.geometry, SiloGeometry)]
    if law == "beverloo" and "k" in params and silos:
        smallest = float(min(hydraulic_diameter([r.scene.geometry.orifice_x for r in silos],
                                                [r.scene.geometry.orifice_y for r in silos])))
        flag = beverloo_annulus_flag(params["k"], silos[0].scene.material.diameter, smallest)
        quality.flags += [flag] if flag else []
    return quality
