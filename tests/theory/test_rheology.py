"""µ(I) (4.4), its inverse and the Barker et al. (2015) well-posedness window."""

import numpy as np
import pytest
from scipy.optimize import brentq

from orchestrator.theory import GLASS_BEADS, DomainError, MuIRheology

# "no NaN, no warning spam": any warning (numpy RuntimeWarning included) fails a test
pytestmark = pytest.mark.filterwarnings("error")


def test_glass_bead_defaults_and_limits() -> None:
    r = GLASS_BEADS
    assert (r.mu_s, r.mu_2, r.I0) == (0.3819, 0.6435, 0.279)
    mu = r.mu_of_I([0.0, r.I0, 1e12])
    assert mu[0] == r.mu_s
    assert mu[1] == pytest.approx((r.mu_s + r.mu_2) / 2, rel=1e-15)   # µ(I0) is the midpoint
    assert mu[2] == pytest.approx(r.mu_2, rel=1e-11)


def test_inverse_round_trip_against_brentq() -> None:
    r = GLASS_BEADS
    mu = np.linspace(r.mu_s, r.mu_2 - 1e-6, 50)
    I = r.I_of_mu(mu)
    assert np.allclose(r.mu_of_I(I), mu, rtol=1e-14, atol=0)
    # independent inversion by a bracketed root of the forward law
    ref = brentq(lambda x: float(r.mu_of_I(x)) - 0.5, 0, 1e3, xtol=1e-15)
    assert float(r.I_of_mu(0.5)) == pytest.approx(ref, rel=1e-12)


def test_well_posed_window() -> None:
    lo, hi = GLASS_BEADS.well_posed_range()
    # Barker et al. (2015) for glass beads (docs/physics.md §3.3): ill-posed below 0.02 and above 0.85
    assert lo == pytest.approx(0.01936, rel=1e-3)
    assert hi == pytest.approx(0.8520, rel=1e-3)
    assert GLASS_BEADS.is_well_posed([0.1, 0.5]).all()
    assert not GLASS_BEADS.is_well_posed([1e-3, 5.0]).any()


@pytest.mark.parametrize("kwargs", [dict(mu_s=-0.1), dict(mu_2=0.3), dict(I0=0.0)])
def test_bad_parameters(kwargs: dict) -> None:
    with pytest.raises(DomainError, match=next(iter(kwargs))):
        MuIRheology(**kwargs)


def test_out_of_range_friction() -> None:
    with pytest.raises(DomainError, match=r"mu = 0\.7 is outside"):
        GLASS_BEADS.I_of_mu([0.5, 0.7])
    with pytest.raises(DomainError, match="I = -1"):
        GLASS_BEADS.mu_of_I(-1.0)
