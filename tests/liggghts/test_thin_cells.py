"""Thin quasi-2-D cells: a silo 1.2 to a few grain diameters deep, between walls or periodic.

The LIGGGHTS tests run small versions of workflows/scenes/silo_thin.toml (150–400 grains, 0.05 s of
discharge: a few seconds each).
"""

from __future__ import annotations

import re

import pytest

from orchestrator.execute import execute
from orchestrator.scene.model import THIN_CELL_MIN_DEPTH

from .conftest import requires_liggghts, scene

D = 5e-4
#: the small thin cell: 12 d wide, 4 d orifice, 0.05 s of discharge
SMALL = ("geometry.width_x=6e-3", "geometry.orifice_x=2e-3", "numerics.duration=0.05",
         "outputs=['flow_rate','orifice_packing']")


def test_reference_thin_cell_is_two_and_a_half_grains_deep():
    geo = scene("silo_thin").geometry
    assert geo.width_y == pytest.approx(2.5 * D) and geo.orifice_y == geo.width_y and not geo.periodic_y


def test_thinner_than_the_minimum_depth_is_refused_with_field_value_and_range():
    with pytest.raises(ValueError, match=r"geometry\.width_y = 0\.00055 m: must be at least 1\.2 grain diameters "
                                         r"\(0\.0006 m.*\[0\.0006, 1000\] m"):
        scene("silo_thin", "geometry.width_y=5.5e-4", "geometry.orifice_y=5.4e-4")
    # a grain exactly wider than the cell: the orifice rule (> d) and the depth rule both name their field
    with pytest.raises(ValueError, match=r"geometry\.orifice_y = 0\.0004 m: must be in \(0\.0005, 0\.0004\]"):
        scene("silo_thin", "geometry.width_y=4e-4", "geometry.orifice_y=4e-4")


def test_only_one_side_may_be_thin():
    with pytest.raises(ValueError, match=r"geometry\.width_y = 0\.00125 m: must be at least 3 grain diameters .*"
                                         r"while geometry\.width_x = 0\.001 m is the thinner side"):
        scene("silo_thin", "geometry.width_x=1e-3", "geometry.orifice_x=1e-3")


@requires_liggghts
@pytest.mark.parametrize("periodic", [False, True])
def test_cell_of_the_minimum_depth_discharges_with_constant_n(tmp_path, periodic):
    """1.2 d deep, one grain layer: pours, settles, discharges through the slot, recycling keeps N."""
    depth = THIN_CELL_MIN_DEPTH * D
    result = execute(scene("silo_thin", *SMALL, f"geometry.width_y={depth}", f"geometry.orifice_y={depth}",
                           "geometry.n_grains=150", f"geometry.periodic_y={'true' if periodic else 'false'}"),
                     tmp_path)
    m = result.metrics
    deck = (result.run_dir / "work" / "in.liggghts").read_text()
    assert re.search(rf"^boundary\s+f {'p' if periodic else 'f'} f", deck, flags=re.M)
    assert m["grains_poured"] == 150 and m["grains_discharged"] > 0 and m["flow_rate_grains_per_s"] > 0
    assert m["n_grains_min"] == m["n_grains_max"] == 150
    assert m["dangerous_builds"] == 0


@requires_liggghts
def test_small_reference_thin_cell_discharges(tmp_path):
    """The 2.5 d cell of silo_thin, 12 d wide: grains stay between the plates (none lost) and flow."""
    m = execute(scene("silo_thin", *SMALL, "geometry.n_grains=400"), tmp_path).metrics
    assert m["n_grains_min"] == m["n_grains_max"] == 400
    assert m["flow_rate_grains_per_s"] > 0 and 0.1 < m["orifice_packing_fraction"] < 0.65
