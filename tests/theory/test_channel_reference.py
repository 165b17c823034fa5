"""The one semi-analytic channel reference (orchestrator.theory.channel) that engines and reports share."""

import numpy as np
import pytest

from orchestrator.theory import DomainError, MuIRheology
from orchestrator.theory.channel import channel_reference
from orchestrator.theory.couette import solve_couette
from orchestrator.theory.poiseuille import beta_asymptote_thesis, solve_poiseuille

Y = np.linspace(0.0, 1.0, 11)


def test_couette_reference_is_solve_couette_and_names_its_numbers() -> None:
    rheology = MuIRheology(0.3, 0.6, 0.3)
    ref = channel_reference("couette", 10.0, eps=0.01, alpha=0.05, rheology=rheology)
    exact = solve_couette(10.0, 0.01, 0.05, rheology)
    # the same closed form on the same inputs: identical to the last bit
    np.testing.assert_array_equal(ref.profiles(Y)["couette"], exact.velocity(Y))
    assert ref.primary is ref.couette
    assert ref.metrics() == {"k1_semi_analytic": exact.k1,
                             "static_height_semi_analytic": exact.static_height,
                             "lambda_c_semi_analytic": exact.lambda_c}


def test_poiseuille_reference_records_an_undefined_variant_instead_of_raising() -> None:
    beta = 1.0  # inside the consistent window (0.874, 1.134), beyond the thesis asymptote 0.723
    assert beta > beta_asymptote_thesis()
    ref = channel_reference("poiseuille", 20.0, beta=beta)
    consistent = solve_poiseuille(beta, 20.0, "consistent")
    assert list(ref.poiseuille) == ["consistent"] and "thesis" in ref.undefined
    metrics = ref.metrics()
    assert metrics["u_max_consistent"] == consistent.u_max and metrics["flows_consistent"] is True
    assert metrics["plug_half_width_consistent"] == consistent.plug_half_width
    assert "beta = 1.0 is outside (0, 0.723" in metrics["thesis_undefined"]
    assert not any(k.endswith("_thesis") for k in metrics)


def test_poiseuille_both_variants_below_the_asymptote() -> None:
    ref = channel_reference("poiseuille", 20.0, beta=0.5)
    assert set(ref.profiles(Y)) == {"consistent", "thesis"} and not ref.undefined
    # β² < 2µs: the consistent variant does not flow, the thesis variant does (§5.4)
    assert ref.metrics()["flows_consistent"] is False and ref.metrics()["u_max_thesis"] > 0.0


def test_primary_raises_when_the_consistent_variant_is_undefined() -> None:
    ref = channel_reference("poiseuille", 20.0, beta=2.0)  # beyond sqrt(2 µ2) = 1.134
    assert set(ref.undefined) == {"consistent", "thesis"}
    with pytest.raises(DomainError, match="beta = 2.0 is outside"):
        ref.primary  # noqa: B018


@pytest.mark.parametrize("flow, kwargs, message", [
    ("inlet", {}, "flow = 'inlet' is outside"),
    ("couette", {"eps": 0.1}, "alpha = None is outside"),
    ("poiseuille", {}, "beta = None is outside"),
    ("couette", {"alpha": -1.0}, "alpha = -1.0 is outside"),
])
def test_bad_reference_inputs_name_the_group(flow: str, kwargs: dict, message: str) -> None:
    with pytest.raises(DomainError, match=message):
        channel_reference(flow, 10.0, **kwargs)
