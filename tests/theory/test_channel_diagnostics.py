"""Profile diagnostics of orchestrator.analysis.channel against profiles whose answers are known."""

import numpy as np
import pytest

from orchestrator.analysis import channel
from orchestrator.theory.couette import solve_couette
from orchestrator.theory.poiseuille import solve_poiseuille

Y = np.linspace(0.0, 1.0, 2001)   # the FEM engine's sampling: spacing 5e-4
SPACING = Y[1] - Y[0]


def test_relative_l2_of_a_scaled_profile_is_the_scale() -> None:
    u = np.sin(np.pi * Y)
    assert channel.relative_l2(Y, 1.01 * u, u) == pytest.approx(0.01, rel=1e-12)
    assert channel.relative_l2(Y, u, u) == 0.0


def test_parabola_peak_to_mean_and_plug_fraction() -> None:
    """4y(1-y): max 1, mean 2/3 → 1.5; within 5 % of the max where |y - 1/2| <= sqrt(0.05)/2."""
    parabola = 4.0 * Y * (1.0 - Y)
    assert channel.peak_to_mean(Y, parabola) == pytest.approx(1.5, rel=1e-6)  # trapezoid error ~h²
    assert channel.plug_fraction(Y, parabola) == pytest.approx(np.sqrt(0.05), abs=2 * SPACING)
    assert channel.peak_to_mean(Y, np.ones_like(Y)) == pytest.approx(1.0, rel=1e-12)


def test_static_height_of_the_two_zone_couette_profile() -> None:
    """Λ = 3Λ_c: the bed is static below y* = 1 - Λ_c/Λ = 2/3 (§5.3.3), found to one sample."""
    exact = solve_couette(3.0 * 2.4843, 0.05, 0.07)
    assert exact.two_zone
    height = channel.static_height(Y, exact.shear_rate(Y))
    assert height == pytest.approx(exact.static_height, abs=2 * SPACING)
    assert channel.static_height(Y, np.zeros_like(Y)) == 1.0          # nothing shears
    assert channel.static_height(Y, np.ones_like(Y)) == 0.0           # shears down to the plate


def test_plug_half_width_of_the_consistent_poiseuille_profile() -> None:
    """β = 1: rigid plug |y* - 1/2| < µs/β² = 0.3819 (§5.4)."""
    exact = solve_poiseuille(1.0, 20.0, "consistent")
    width = channel.plug_half_width(Y, exact.shear_rate(Y))
    assert width == pytest.approx(exact.plug_half_width, abs=2 * SPACING)
    assert channel.plug_half_width(Y, np.zeros_like(Y)) == 0.5


def test_lambda_c_from_the_critical_stress() -> None:
    """k1 = µs(1 + εΛ_c) inverted; no Λ_c without gravity."""
    assert channel.lambda_c_from_stress(0.3819 * (1 + 0.05 * 2.5), 0.05, 0.3819) == pytest.approx(2.5)
    assert channel.lambda_c_from_stress(0.5, 0.0, 0.3819) is None
