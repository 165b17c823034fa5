"""silo_small on both engines: the same discharge rate and packing at the orifice (real LIGGGHTS).

About 35 s of LIGGGHTS and 80 s of the native engine on one core, hence ``slow``. Measured
(seeds 12345 and 777): Q = 2275 ± 225 and 2489 ± 168 grains/s on LIGGGHTS, 2487 ± 138 and
2411 ± 167 on the native engine; φ above the orifice 0.328, 0.351 (LIGGGHTS) and 0.347, 0.348
(native). φ varies by ~0.02 from seed to seed on either engine, more than its naive SEM (~0.004)
says, because successive snapshots are correlated.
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
