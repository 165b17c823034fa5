"""The µ(I) closure of the weak forms (forms.MuIClosure), assembled by DOLFINx at given |γ̇|, P."""

from __future__ import annotations

import math

import pytest

pytest.importorskip("dolfinx")

import dolfinx  # noqa: E402
import ufl  # noqa: E402
from mpi4py import MPI  # noqa: E402
from petsc4py import PETSc  # noqa: E402

from orchestrator.engines.fenicsx import compat  # noqa: E402
from orchestrator.engines.fenicsx.forms import MuIClosure  # noqa: E402

MU_S, MU_2, I0, C = 0.3819, 0.6435, 0.279, 0.05


def _value(expr_of, rate: float, pressure: float) -> float:
    """∫_0^1 expr dx on one cell, with |γ̇|² and P as Constants: the expression's value."""
    mesh = compat.create_interval(MPI.COMM_SELF, 1, (0.0, 1.0))
    rate_sq = dolfinx.fem.Constant(mesh, PETSc.ScalarType(rate**2))
    P = dolfinx.fem.Constant(mesh, PETSc.ScalarType(pressure))
    form = dolfinx.fem.form(expr_of(rate_sq, P) * ufl.dx(domain=mesh))
    return float(dolfinx.fem.assemble_scalar(form))


def mu_of(rate: float, pressure: float) -> float:
    """µ(I) (4.4) at I = c·rate/sqrt(P), the numpy way."""
    inertial = C * rate / math.sqrt(pressure)
    return MU_S + (MU_2 - MU_S) * inertial / (I0 + inertial)


@pytest.mark.parametrize("kind, delta, rate, expected", [
    ("sqrt", 1e-2, 0.0, 1e-2),                       # sqrt(0 + δ²)
    ("sqrt", 1e-2, 3.0, math.sqrt(9.0 + 1e-4)),
    ("floor", 1e-3, 1e-5, 1e-3),                     # max(|γ̇|, γ_min): the floor acts
    ("floor", 1e-3, 2.0, 2.0),                       # ... and not above it
    ("clip", 1e-2, 1e-6, mu_of(1e-6, 2.0) * 2.0 * 1e-2),   # |γ̇| < µP/η_max: η = η_max
    ("clip", 1e-2, 5.0, 5.0),
])
def test_regularised_rate_of_each_kind(kind: str, delta: float, rate: float, expected: float) -> None:
    closure = MuIClosure(MU_S, MU_2, I0, C, kind, delta)
    got = _value(lambda r2, P: closure.regularised_rate(r2, P), rate, 2.0)
    # one product and a sqrt in double precision; the 1e-30 guard of floor/clip is below it
    assert got == pytest.approx(expected, rel=1e-13)


def test_viscosity_is_friction_times_pressure_over_the_regularised_rate() -> None:
    """η = µ(I)P/|γ̇|_r, I taken at |γ̇|_r."""
    sqrt_form = MuIClosure(MU_S, MU_2, I0, C, "sqrt", 1e-2)
    rate_r = math.sqrt(0.5**2 + 1e-4)
    eta = _value(lambda r2, P: sqrt_form.viscosity(r2, P), 0.5, 1.5)
    assert eta == pytest.approx(mu_of(rate_r, 1.5) * 1.5 / rate_r, rel=1e-13)


def test_clip_caps_eta_at_eta_max_up_to_the_friction_ratio() -> None:
    """'clip' floors the rate at µ(I(|γ̇|))P/η_max, then takes I at that floored rate: in a plug
    η = η_max µ(I_r)/µ(I), a hair above η_max (at most µ2/µs), never the unbounded µP/|γ̇|."""
    eta_max = 1e2
    clip = MuIClosure(MU_S, MU_2, I0, C, "clip", 1.0 / eta_max)
    for rate in (1e-8, 1e-3):
        floored = mu_of(rate, 1.5) * 1.5 / eta_max
        eta = _value(lambda r2, P: clip.viscosity(r2, P), rate, 1.5)
        assert eta == pytest.approx(eta_max * mu_of(floored, 1.5) / mu_of(rate, 1.5), rel=1e-13)
        assert eta_max <= eta < eta_max * MU_2 / MU_S
    sheared = _value(lambda r2, P: clip.viscosity(r2, P), 100.0, 1.5)
    assert sheared == pytest.approx(mu_of(100.0, 1.5) * 1.5 / 100.0, rel=1e-13)  # untouched
