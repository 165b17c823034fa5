"""Grain–wall contact properties apart from grain–grain, and Hertz moduli outside LIGGGHTS's SI range.

Real LIGGGHTS runs of one binary collision each (a few seconds): the restitution and contact time
are measured from the trajectory, not read back from the deck.
"""

from __future__ import annotations

import math
import re

import pytest

from orchestrator.engines.liggghts.deck import build_deck
from orchestrator.execute import execute
from orchestrator.scene import scene_from_dict
from orchestrator.scene.derived import dem_contact
from orchestrator.theory.contact import hertz_collision_time

from .conftest import hertz_collision, requires_liggghts, scene


def _on_wall(base):
    raw = base.model_dump(mode="json", exclude_none=True)
    raw["geometry"]["target"] = "wall"
    return scene_from_dict(raw)


@requires_liggghts
def test_grain_wall_restitution_differs_from_grain_grain(tmp_path):
    """e_n,w = 0.5 on the wall while e_n = 0.885 between grains: the wall collision gives back 0.5.

    The tolerance, 2 %, is the velocity-Verlet error of e_n at dt = t_c/100 for this strong damping
    (docs/liggghts.md: +0.22 % at e_n = 0.885; the error grows with γ_n t_c = -2 ln e_n, 6× larger here).
    """
    wall = execute(scene("collision_liggghts", 'geometry.target="wall"', "material.wall_restitution=0.5"),
                   tmp_path / "wall").metrics
    pair = execute(scene("collision_liggghts", "material.wall_restitution=0.5"), tmp_path / "pair").metrics
    assert wall["restitution_requested"] == 0.5 and pair["restitution_requested"] == 0.885
    assert wall["restitution_measured"] == pytest.approx(0.5, rel=0.02)
    assert pair["restitution_measured"] == pytest.approx(0.885, rel=0.005)
    assert wall["contact_time_measured"] == pytest.approx(1e-5, rel=0.01)


@requires_liggghts
def test_soft_hertz_grains_of_one_megapascal_collide(tmp_path):
    """E = 1e6 Pa is below LIGGGHTS's SI floor (5e6 Pa): the deck says soft_particles and the
    collision gives back e_n and the Hertz t_c (the damped contact lasts up to 15 % longer than
    the elastic estimate, as for the stiff case of test_runs.py)."""
    result = execute(hertz_collision(youngs_modulus=1e6), tmp_path)
    deck = (result.run_dir / "work" / "in.liggghts").read_text()
    assert re.search(r"^soft_particles\s+yes\s*$", deck, flags=re.M)
    m = result.metrics
    assert m["restitution_measured"] == pytest.approx(0.885, rel=0.01)
    assert 1.0 < m["contact_time_measured"] / m["contact_time_requested"] < 1.15


@requires_liggghts
def test_hard_hertz_grains_above_one_gigapascal_collide(tmp_path):
    """E = 1e10 Pa (glass is 6e10) is above LIGGGHTS's SI ceiling (1e9 Pa): hard_particles."""
    result = execute(hertz_collision(youngs_modulus=1e10), tmp_path)
    assert "hard_particles  yes" in (result.run_dir / "work" / "in.liggghts").read_text()
    assert result.metrics["restitution_measured"] == pytest.approx(0.885, rel=0.01)


@requires_liggghts
def test_wall_youngs_modulus_sets_the_grain_wall_hertz_contact(tmp_path):
    """Soft grains (1e6 Pa) on a stiff wall (1e9 Pa): E* = 1/((1-ν²)(1/E + 1/E_w)), twice that of a
    wall of the grains' own modulus, so t_c is 2^(-2/5) = 0.76 of it. The measured t_c follows the
    stiff-wall estimate (within the 15 % damping excess) and is clearly shorter than the soft-wall one."""
    sc = _on_wall(hertz_collision(youngs_modulus=1e6, wall_youngs_modulus=1e9, wall_restitution=0.6))
    result = execute(sc, tmp_path)
    deck = (result.run_dir / "work" / "in.liggghts").read_text()
    assert re.search(r"^fix\s+m_E all property/global youngsModulus peratomtype 1000000 1000000000\s*$", deck, flags=re.M)
    m = result.metrics
    assert m["restitution_measured"] == pytest.approx(0.6, rel=0.01)
    contact = dem_contact(sc)
    soft_wall = hertz_collision_time(contact.grain_mass, 2.5e-4, 1e6, 0.3, 0.2)
    stiffening = 2.0 / (1.0 + 1e6 / 1e9)  # E_eq / E = 2 E_w / (E + E_w), t_c ∝ E_eq^(-2/5)
    assert contact.grain_wall.contact_time == pytest.approx(soft_wall * stiffening ** -0.4, rel=1e-9)
    assert 1.0 < m["contact_time_measured"] / contact.grain_wall.contact_time < 1.15
    assert m["contact_time_measured"] < 0.9 * soft_wall


def test_wall_properties_default_to_the_grains_and_stay_out_of_hooke():
    """Without wall_* fields every pair has the grains' e_n (and E); a hooke scene refuses a wall modulus."""
    base = scene("collision_liggghts")
    contact = dem_contact(base)
    assert contact.grain_wall.restitution == contact.grain_grain.restitution == 0.885
    assert "soft_particles" not in build_deck(base).text and "hard_particles" not in build_deck(base).text
    with pytest.raises(ValueError, match=r"material\.wall_youngs_modulus: used by contact_model = 'hertz' only"):
        scene("collision_liggghts", "material.wall_youngs_modulus=1e9")
    with pytest.raises(ValueError, match=r"material\.wall_restitution.*\[0\.01, 1\]"):
        scene("collision_liggghts", "material.wall_restitution=1.5")
    assert math.isclose(dem_contact(hertz_collision(youngs_modulus=1e7)).grain_wall.contact_time,
                        hertz_collision_time(contact.grain_mass, 2.5e-4, 1e7, 0.3, 0.2))
