"""Rendered decks: golden files, and the effects/outputs rules seen in the deck text.

Regenerate the golden decks after an intended change with GRAINFLOW_REGEN_GOLDEN=1.
"""

from __future__ import annotations

import math
import os
import re
from pathlib import Path

import numpy as np
import pytest

from orchestrator.engines.liggghts import geometry as geom
from orchestrator.engines.liggghts.deck import build_deck
from orchestrator.engines.liggghts.engine import LiggghtsEngine
from orchestrator.errors import InputError

from .conftest import scene

GOLDEN = Path(__file__).parent / "golden"


def _volatile(text: str) -> str:
    """The version line changes with every release; the rest must not change silently."""
    return re.sub(r"^# grainflow \S+:", "# grainflow <version>:", text, flags=re.M)


@pytest.mark.parametrize("name", ["collision_liggghts", "silo_small", "silo_thesis"])
def test_golden_decks(name):
    text = _volatile(build_deck(scene(name)).text)
    golden = GOLDEN / f"{name}.in"
    if os.environ.get("GRAINFLOW_REGEN_GOLDEN"):
        golden.write_text(text)
    assert text == golden.read_text(), f"deck of {name} changed; GRAINFLOW_REGEN_GOLDEN=1 to accept"


def _commands(text: str) -> list[str]:
    return [line for line in text.splitlines() if line and not line.startswith("#")]


def test_without_friction_no_tangential_history():
    text = build_deck(scene("silo_small", 'effects=["gravity", "recycling"]', 'outputs=["flow_rate"]')).text
    commands = "\n".join(_commands(text))
    assert "tangential history" not in commands
    assert "pair_style      gran model hooke/stiffness tangential no_history" in commands
    assert "coefficientFriction peratomtypepair 2 0 0 0 0" in commands


def test_wall_friction_alone_keeps_history_on_walls_only():
    text = build_deck(scene("silo_small", 'effects=["gravity", "wall_friction", "recycling"]',
                            'outputs=["flow_rate"]')).text
    pair = next(c for c in _commands(text) if c.startswith("pair_style"))
    walls = [c for c in _commands(text) if "wall/gran" in c]
    assert "no_history" in pair and all("tangential history" in w for w in walls)


def test_without_gravity_no_gravity_fix():
    text = build_deck(scene("collision_liggghts")).text
    assert not any(c.startswith("fix") and " gravity " in f"{c} " for c in _commands(text))
    with_g = build_deck(scene("collision_liggghts", 'effects=["gravity"]')).text
    assert "fix             gravity all gravity 9.81 vector 0 0 -1" in with_g


def test_rotation_selects_the_integrator():
    rotating = build_deck(scene("silo_small")).text
    assert "fix             integrate all nve/sphere" in rotating
    fixed = build_deck(scene("silo_small", 'effects=["gravity", "friction", "recycling"]',
                             'outputs=["flow_rate"]')).text
    assert "fix             integrate all nve\n" in fixed


def test_rolling_friction_effect():
    text = build_deck(scene("silo_small", 'effects=["gravity", "friction", "rotation", "rolling_friction"]',
                            "material.rolling_friction=0.1", 'outputs=["flow_rate"]')).text
    assert "rolling_friction cdt" in next(c for c in _commands(text) if c.startswith("pair_style"))
    assert "coefficientRollingFriction peratomtypepair 2 0.1 0.1 0.1 0.1" in text


def test_dump_only_for_outputs_that_need_particles():
    flow_only = build_deck(scene("silo_small", 'outputs=["flow_rate"]')).text
    assert "dump" not in "\n".join(_commands(flow_only))
    packing = build_deck(scene("silo_small", 'outputs=["orifice_packing"]')).text
    dump = next(c for c in _commands(packing) if c.startswith("dump "))
    assert dump.split()[6:] == ["x", "y", "z", "radius"]
    assert "dump_modify     grains region sampled" in packing
    assert "massflow" not in packing  # no counting without flow_rate


def test_wall_forces_are_stored_only_for_the_janssen_output():
    plain = build_deck(scene("silo_small")).text
    assert "store_force" not in plain and "janssen" not in plain
    deck = build_deck(scene("silo_janssen"))
    commands = [" ".join(c.split()) for c in _commands(deck.text)]
    walls = [c for c in commands if c.startswith("fix wall_") or c.startswith("fix walls ")]
    assert len(walls) == 6 and all(c.endswith("store_force yes") for c in walls[:5])  # 4 sides, floor+lid
    assert not walls[-1].endswith("store_force yes")  # the floor-only fix after opening: not needed
    dump = next(c for c in commands if c.startswith("dump janssen"))
    assert dump.split()[5:] == ["janssen.dump", "z", "radius", "f_force_walls[3]",
                                "f_force_wall_x0[1]", "f_force_wall_x0[3]", "f_force_wall_x1[1]", "f_force_wall_x1[3]",
                                "f_force_wall_y0[2]", "f_force_wall_y0[3]", "f_force_wall_y1[2]", "f_force_wall_y1[3]"]
    periodic = build_deck(scene("silo_janssen", "geometry.periodic_y=true", "geometry.orifice_y=6e-3")).text
    assert "f_force_wall_y0" not in periodic and "f_force_wall_x1[1]" in periodic
    no_walls = scene("silo_janssen", "geometry.periodic_x=true", "geometry.periodic_y=true",
                     "geometry.orifice_x=6e-3", "geometry.orifice_y=6e-3")
    with pytest.raises(InputError, match="janssen_stress.*no side wall"):
        LiggghtsEngine().check(no_walls)


def test_no_recycling_no_reinsertion():
    text = build_deck(scene("silo_small", 'effects=["gravity", "friction"]', 'outputs=["flow_rate"]')).text
    assert "fix recycle" not in text and "delete_atoms    region below" in text
    assert "seeds.txt" not in build_deck(scene("silo_small", 'effects=["gravity"]',
                                               'outputs=["flow_rate"]')).files


def test_deck_comments_show_derived_values():
    text = build_deck(scene("silo_small")).text
    assert "t_c = 0.0002 s, e_n = 0.885, k_n = 20.21690412 N/m" in text  # grain–grain
    assert "k_n = 40.43380825 N/m" in text  # grain–wall: m_ij = m, same t_c
    assert "dt = 4e-06 s = 0.02 t_c" in text


def test_periodic_sides_have_no_side_walls():
    text = build_deck(scene("silo_small", "geometry.periodic_y=true", "geometry.orifice_y=6e-3")).text
    assert "boundary        f p f" in text
    assert "yplane" not in text and "xplane" in text


@pytest.mark.parametrize(("np_", "grid"), [(1, (1, 1, 1)), (2, (2, 1, 1)), (4, (2, 2, 1)), (3, (3, 1, 1))])
def test_processor_grid_splits_the_floor_not_z(np_, grid):
    assert geom.processor_grid(np_, 0.0125, 0.0125) == grid
    assert f"processors      {' '.join(map(str, grid))}" in build_deck(scene("silo_small"), np_).text


def test_floor_mesh_has_the_orifice_cut_out():
    geo = scene("silo_small").geometry
    tri = geom.floor_triangles(geo)
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    assert len(tri) == 16
    assert area.sum() == pytest.approx(geo.width_x * geo.width_y - geo.orifice_x * geo.orifice_y, rel=1e-12)
    centroids = tri.mean(axis=1)
    x0, x1, y0, y1 = geom.orifice_bounds(geo)
    in_hole = (centroids[:, 0] > x0) & (centroids[:, 0] < x1) & (centroids[:, 1] > y0) & (centroids[:, 1] < y1)
    assert not in_hole.any()


def test_orifice_at_a_wall_writes_no_degenerate_triangle():
    geo = scene("silo_small", "geometry.orifice_center=[1.25e-3, 3e-3]").geometry
    tri = geom.floor_triangles(geo)
    area = 0.5 * np.linalg.norm(np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]), axis=1)
    assert len(tri) == 10 and area.min() > 0  # 2 × 3 cells, one of them the hole


def test_orifice_smaller_than_a_grain_is_refused_before_running():
    with pytest.raises(InputError, match=r"geometry.orifice_x = 0.0004 m: must be in \(0.0005, 0.006\]"):
        scene("silo_small", "geometry.orifice_x=4e-4")


def test_box_too_small_for_the_grains_is_refused():
    with pytest.raises(InputError, match="geometry.n_grains: 9000 grains"):
        LiggghtsEngine().check(scene("silo_small", "geometry.n_grains=9000"))


def test_deck_plan_is_typed_and_matches_the_deck_text():
    """The numbers the engine and the analysis read back are a frozen SiloPlan, and they are the
    ones the deck runs (dump interval, chunk length, walls)."""
    import dataclasses

    from orchestrator.engines.liggghts.deck import CollisionPlan, SiloPlan

    deck = build_deck(scene("silo_janssen"))
    plan = deck.plan
    assert isinstance(plan, SiloPlan)
    with pytest.raises(dataclasses.FrozenInstanceError):
        plan.n_grains = 1  # type: ignore[misc]
    commands = [" ".join(c.split()) for c in _commands(deck.text)]
    assert f"dump grains all custom {plan.dump_every} dump.grains" in " ".join(commands) or not plan.dump_columns
    assert f"run {plan.chunk_steps}" in commands
    geo = scene("silo_janssen").geometry
    assert sum(w.width for w in plan.side_walls) == pytest.approx(2 * (geo.width_x + geo.width_y))
    assert plan.discharge_time == pytest.approx(plan.discharge_steps * plan.time_step)
    assert plan.discharge_time >= scene("silo_janssen").numerics.duration
    collision = build_deck(scene("collision_liggghts")).plan
    assert isinstance(collision, CollisionPlan) and collision.simulated_time == collision.steps * collision.time_step


def test_primes_from_matches_trial_division_and_fits_liggghts_integers():
    from orchestrator.engines.liggghts.deck import INT32_MAX, SEED_CEILING, RECYCLE_SEEDS, primes_from, seed_start

    def is_prime(n: int) -> bool:
        return n > 1 and all(n % p for p in range(2, math.isqrt(n) + 1))

    assert primes_from(10_000, 200) == [n for n in range(10_007, 12_000) if is_prime(n)][:200]
    assert primes_from(15_485_860, 3) == [15_485_863, 15_485_867, 15_485_917]  # the millionth prime, then on
    top = primes_from(seed_start(2**31 - 1), 3 + RECYCLE_SEEDS)
    assert len(top) == 3 + RECYCLE_SEEDS and all(is_prime(p) for p in top[:5]) and top[-1] <= INT32_MAX
    assert seed_start(2**31 - 1) < SEED_CEILING


def test_different_seeds_pour_with_different_primes():
    """Seeds 0–7 all started at the prime 10 007 once, so their runs were the same run."""
    from orchestrator.engines.liggghts.deck import RECYCLE_SEEDS, primes_from, seed_start

    starts = [seed_start(s) for s in range(10_000)]
    assert len(set(starts)) == len(starts)
    sequences = [set(primes_from(seed_start(s), 3 + RECYCLE_SEEDS)) for s in range(20)]
    assert all(not (a & b) for i, a in enumerate(sequences) for b in sequences[i + 1:])
    decks = {build_deck(scene("silo_small", f"seed={s}")).files["seeds.txt"] for s in range(8)}
    assert len(decks) == 8


def test_deck_at_the_longest_duration_is_built_at_once_with_a_cycle_of_seeds():
    """A long discharge used to write one prime seed per recycling chunk (found by trial division:
    minutes in Python for 1e4 s before LIGGGHTS started). Now seeds.txt holds at most
    RECYCLE_SEEDS and the deck cycles through it; the loops still cover the whole duration, and
    overshoot it by less than one chunk per cycle. The duration is the longest a DEM scene may
    simulate (scene.feasibility), thousands of chunks."""
    import threading

    from orchestrator.engines.liggghts.deck import RECYCLE_SEEDS
    from orchestrator.scene.feasibility import MAX_DEM_SIMULATED_TIME

    settle = scene("silo_small").numerics.settle_time
    longest = MAX_DEM_SIMULATED_TIME - settle
    built = []
    worker = threading.Thread(
        target=lambda: built.append(build_deck(scene("silo_small", f"numerics.duration={longest!r}"))))
    worker.start()
    worker.join(timeout=60)  # a generous bound (it takes ~30 ms): this asserts it completes, not its speed
    assert built, f"building the deck of a {longest:g} s discharge did not complete in 60 s"
    deck = built[0]
    seeds = deck.files["seeds.txt"].split()
    cycles = int(re.search(r"^variable\s+cycle loop (?:\S+ )?(\d+)$", deck.text, flags=re.M).group(1))
    chunks = int(re.search(r"^variable\s+chunk loop (?:\S+ )?(\d+)$", deck.text, flags=re.M).group(1))
    chunk_steps = deck.plan.chunk_steps
    assert len(seeds) == chunks <= RECYCLE_SEEDS and len(set(seeds)) == len(seeds)
    discharge = cycles * chunks * chunk_steps * deck.plan.time_step
    assert cycles > 1 and longest <= discharge < longest + (cycles + 1) * chunk_steps * deck.plan.time_step
    assert discharge == pytest.approx(deck.plan.discharge_time)


@pytest.mark.parametrize("material, geometry, numerics, field, bound", [
    ({"stiffness": 1e300}, {}, {}, "material.stiffness = 1e+300 N/m", r"allowed material\.stiffness ≤ (?P<v>\S+) N/m"),
    ({}, {"height": 1e300}, {}, "geometry.height = 1e+300 m", r"allowed geometry\.height ≤ (?P<v>\S+) m"),
    ({}, {"width_x": 1e3}, {}, "geometry.width_x = 1000 m", r"allowed geometry\.width_x ≤ (?P<v>\S+) m"),
    ({}, {}, {"settle_time": 1e4}, "numerics.settle_time = 10000 s", r"allowed numerics\.settle_time ≤ (?P<v>\S+) s"),
    ({}, {}, {"time_step": 1e-15}, "numerics.time_step = 1e-15 s", r"allowed numerics\.time_step ≥ (?P<v>\S+) s"),
])
def test_values_liggghts_cannot_represent_are_refused_with_field_value_and_range(tmp_path, material, geometry,
                                                                                 numerics, field, bound):
    """Step counts beyond LIGGGHTS's 32-bit integers, or a box beyond its neighbour bins, are
    refused before anything is written (stiffness = 1e300 gave 'timestep 1.8e-155' and a 100-digit
    insert_every; height = 1e300 crashed LIGGGHTS).

    The scene model's own bounds (scene.feasibility) refuse these values first; the engine's
    limits stand behind them for any scene that reaches it, so they are checked here on the same
    values set past validation (``model_copy`` does not validate)."""
    from orchestrator.execute import execute
    from orchestrator.paths import SCENES
    from orchestrator.scene import scene_from_dict
    from orchestrator.scene.loading import read_toml

    raw = read_toml(SCENES / "silo_small.toml")
    if "stiffness" in material:
        del raw["material"]["contact_time"]
    raw["material"].update(material)
    raw["geometry"].update(geometry)
    raw["numerics"].update(numerics)
    path = field.split(" = ")[0]
    with pytest.raises(InputError, match=re.escape(path.split(".")[0])):
        scene_from_dict(raw)  # refused by the scene model, before any engine

    base = scene("silo_small")
    updates = {"material": material | ({"contact_time": None} if "stiffness" in material else {}),
               "geometry": geometry, "numerics": numerics}
    past = base.model_copy(update={section: getattr(base, section).model_copy(update=values)
                                   for section, values in updates.items() if values})
    with pytest.raises(InputError) as info:
        execute(past, tmp_path)
    message = str(info.value)
    assert message.startswith(field) and re.search(bound, message), message
    assert not any(tmp_path.iterdir())
    # the bound it gives is one LIGGGHTS can run: the value at the bound passes the check
    allowed = float(re.search(bound, message).group("v"))
    section, key = path.split(".")
    at_bound = {key: allowed * (0.999 if "≤" in message else 1.001)}
    LiggghtsEngine().check(past.model_copy(update={section: getattr(past, section).model_copy(update=at_bound)}))


def test_a_collision_too_short_for_its_trajectory_is_refused():
    from orchestrator.paths import SCENES
    from orchestrator.scene import scene_from_dict
    from orchestrator.scene.loading import read_toml

    raw = read_toml(SCENES / "collision_liggghts.toml")
    del raw["material"]["contact_time"]
    raw["material"]["stiffness"] = 1e300
    with pytest.raises(InputError, match=r"material\.stiffness = 1e\+300: must be in"):
        scene_from_dict(raw)  # the scene model's bound comes first
    base = scene("collision_liggghts")
    past = base.model_copy(update={"material": base.material.model_copy(
        update={"stiffness": 1e300, "contact_time": None})})
    with pytest.raises(InputError, match=r"^material\.stiffness = 1e\+300 N/m: the contact lasts .* allowed "
                                         r"material\.stiffness ≤ [\d.e+]+ N/m"):
        LiggghtsEngine().check(past)
