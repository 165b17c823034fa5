"""silo_small on both engines: the same discharge rate and packing at the orifice (real LIGGGHTS).

About 20 s of each engine on one core, hence ``slow``. Measured (seed 12345): Q = 2280 ± 188
grains/s on LIGGGHTS, 2487 ± 191 on the native engine; φ above the orifice 0.328 and 0.347 (seed
777: 0.351 and 0.348). φ varies by ~0.02 from seed to seed on either engine, more than its naive
SEM (~0.004) says, because successive snapshots are correlated: the 0.02 bound is tight.
"""

from __future__ import annotations

import math

import pytest

from orchestrator.execute import execute

from .conftest import requires_liggghts, scene


@pytest.mark.slow
@requires_liggghts
def test_silo_small_discharges_alike_on_both_engines(tmp_path):
    liggghts = execute(scene("silo_small"), tmp_path / "liggghts").metrics
    native = execute(scene("silo_small_native"), tmp_path / "native").metrics
    combined = math.hypot(liggghts["flow_rate_ci95"], native["flow_rate_ci95"])
    assert abs(native["flow_rate_grains_per_s"] - liggghts["flow_rate_grains_per_s"]) < 2 * combined
    assert abs(native["orifice_packing_fraction"] - liggghts["orifice_packing_fraction"]) < 0.02
    assert native["n_grains_min"] == native["n_grains_max"] == 1500
