"""LIGGGHTS decks from a validated scene: a context of derived numbers, rendered by Jinja2.

Everything the deck contains comes from the scene through :func:`silo_context` or
:func:`collision_context`; the templates (``templates/liggghts/*.j2``) only lay it out. Only the
scene's effects and outputs appear: no gravity fix without ``gravity``, ``tangential no_history``
without ``friction``, ``nve`` (no angular integration) without ``rotation``, a dump only for
outputs that need particles, with only their columns.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import jinja2

import orchestrator
from orchestrator.analysis.silo import PACKING_SLAB, orifice_bounds
from orchestrator.analysis.silo_levels import (  # noqa: F401  (FILL_PACKING: read by the engine and results)
    DEFAULT_SNAPSHOTS, FILL_PACKING, FLOW_SAMPLES, recycle_chunk_steps)
from orchestrator.engines.liggghts import geometry as geom
from orchestrator.io.atomic import atomic_write_text
from orchestrator.paths import TEMPLATES
from orchestrator.scene import CollisionGeometry, Effect, Output, Scene, SiloGeometry, scene_hash
from orchestrator.scene.derived import DemContact, dem_contact

#: Grains are poured in waves, each filling the free space of the fill region up to about this
#: packing fraction (random sequential insertion jams near 0.38); the fill region reaches at most
#: FILL_REGION_FACTOR × the expected fill height, and at most MAX_WAVES waves are poured.
INSERT_PACKING = 0.25
FILL_REGION_FACTOR = 2.5
MAX_WAVES = 20
#: Neighbour skin [grain diameters].
SKIN = 0.25
#: The particle dump of a silo run, in its work folder.
DUMP_FILE = "dump.grains"
#: The wall forces of the settled column (output ``janssen_stress``), and how long they are sampled.
JANSSEN_FILE = "janssen.dump"
JANSSEN_TIME = 5e-3  # s, after settling, orifice closed
JANSSEN_SNAPSHOTS = 10
#: Collision: the grains start this fraction of t_c × closing speed apart, and the run lasts
#: until this many t_c after the expected end of contact.
COLLISION_GAP = 0.25
COLLISION_TAIL = 0.5
#: Dump columns in LIGGGHTS order, and which outputs need which.
DUMP_COLUMNS = ("id", "type", "x", "y", "z", "vx", "vy", "vz", "omegax", "omegay", "omegaz", "radius")
OUTPUT_COLUMNS: dict[Output, frozenset[str]] = {
    Output.ORIFICE_PACKING: frozenset({"x", "y", "z", "radius"}),
    Output.VELOCITY_PROFILES: frozenset({"x", "y", "z", "vz"}),
    Output.PARTICLES_VTK: frozenset({"id", "type", "x", "y", "z", "vx", "vy", "vz", "radius"}),
}


def g(value: float) -> str:
    """A number as the deck writes it: 10 significant digits, no trailing zeros."""
    return f"{value:.10g}"


def pairwise(grain_grain: float, grain_wall: float) -> str:
    """The 2 × 2 ``peratomtypepair`` matrix (types 1 grain, 2 wall): gg, gw, gw, gw."""
    return " ".join(g(v) for v in (grain_grain, grain_wall, grain_wall, grain_wall))


def _environment() -> jinja2.Environment:
    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(TEMPLATES / "liggghts"),
        undefined=jinja2.StrictUndefined,
        trim_blocks=True,
        lstrip_blocks=True,
        keep_trailing_newline=True,
    )
    env.filters["g"] = g
    env.globals["pairwise"] = pairwise
    return env


def primes_from(start: int, count: int) -> list[int]:
    """The ``count`` primes ≥ ``start`` (LIGGGHTS wants prime seeds > 10000)."""
    primes: list[int] = []
    candidate = max(start, 10007)
    while len(primes) < count:
        if all(candidate % p for p in range(2, math.isqrt(candidate) + 1)):
            primes.append(candidate)
        candidate += 1
    return primes


@dataclass(frozen=True)
class Deck:
    """A rendered deck and the files it reads, plus the numbers the engine needs afterwards."""

    text: str
    files: dict[str, str] = field(default_factory=dict)  # extra file name → content
    meta: dict[str, Any] = field(default_factory=dict)

    def write(self, folder: Path, name: str = "in.liggghts") -> list[Path]:
        """Write the deck and its text files into ``folder``; returns the paths."""
        paths = [atomic_write_text(folder / name, self.text)]
        paths += [atomic_write_text(folder / fname, content) for fname, content in self.files.items()]
        return paths


def _common(scene: Scene, contact: DemContact, title: str) -> dict[str, Any]:
    mat = scene.material
    friction = scene.has(Effect.FRICTION)
    wall_friction = scene.has(Effect.WALL_FRICTION)
    rolling = scene.has(Effect.ROLLING_FRICTION)

    def model(tangential_history: bool) -> str:
        normal = "hertz" if mat.contact_model == "hertz" else "hooke/stiffness"
        text = f"model {normal} tangential {'history' if tangential_history else 'no_history'}"
        if rolling:
            text += " rolling_friction cdt"
        return text

    return {
        "version": orchestrator.__version__,
        "title": title,
        "scene": scene,
        "scene_hash": scene_hash(scene),
        "contact": contact,
        "contact_label": "hertz" if mat.contact_model == "hertz" else "hooke/stiffness, absolute_damping off",
        "pair_model": model(friction),
        "wall_model": model(wall_friction),
        "friction_gg": mat.friction if friction else 0.0,
        "friction_gw": mat.wall_friction if wall_friction else 0.0,
        "rolling": rolling,
        "gravity": scene.has(Effect.GRAVITY),
        "integrator": "nve/sphere" if scene.has(Effect.ROTATION) else "nve",
        "skin": SKIN * mat.diameter,
    }


def collision_context(scene: Scene) -> dict[str, Any]:
    """Template context of a binary collision along z (grain–grain or grain on the plane z = 0)."""
    geo = scene.geometry
    assert isinstance(geo, CollisionGeometry)
    contact = dem_contact(scene)
    d = scene.material.diameter
    r = d / 2
    pair = contact.grain_wall if geo.target == "wall" else contact.grain_grain
    v = geo.impact_velocity
    gap = COLLISION_GAP * pair.contact_time * v
    steps = math.ceil((gap / v + (1.0 + COLLISION_TAIL) * pair.contact_time) / contact.time_step)
    if geo.target == "wall":
        atoms = [{"z": r + gap, "vz": -v}]
        domain = (-d, d, -d, d, -d, 3 * d + gap)
        line, title = "${t} ${z1} ${vz1}", "# time z1 vz1"
    else:
        atoms = [{"z": -(r + gap / 2), "vz": v / 2}, {"z": r + gap / 2, "vz": -v / 2}]
        domain = (-d, d, -d, d, -2 * d - gap, 2 * d + gap)
        line, title = "${t} ${z1} ${z2} ${vz1} ${vz2}", "# time z1 z2 vz1 vz2"
    ctx = _common(scene, contact, f"binary collision, grain on {geo.target}")
    ctx.update(
        geo=geo,
        boundary="f f f",
        processors=(1, 1, 1),
        domain=domain,
        atoms=atoms,
        gap=gap,
        steps=steps,
        thermo_every=steps,
        trajectory_line=line,
        trajectory_title=title,
    )
    return ctx


def dump_columns(scene: Scene) -> list[str]:
    """Columns the requested outputs need, in LIGGGHTS order (omega only with rotation)."""
    needed: set[str] = set()
    for output, columns in OUTPUT_COLUMNS.items():
        if scene.wants(output):
            needed |= columns
    if scene.wants(Output.PARTICLES_VTK) and scene.has(Effect.ROTATION):
        needed |= {"omegax", "omegay", "omegaz"}
    return [c for c in DUMP_COLUMNS if c in needed]


#: Per-grain vertical force of the floor (and lid) mesh wall fix, stored with ``store_force yes``.
FLOOR_FORCE_COLUMN = "f_force_walls[3]"


def wall_force_columns(wall: dict[str, Any]) -> tuple[str, str]:
    """Dump columns of a side wall's normal and vertical (friction) force on each grain [N]."""
    normal = 1 if wall["plane"] == "xplane" else 2
    return f"f_force_{wall['id']}[{normal}]", f"f_force_{wall['id']}[3]"


def janssen_columns(side_walls: list[dict[str, Any]]) -> list[str]:
    """Dump columns of the Janssen measurement: height, radius, the floor's vertical force and
    each side wall's :func:`wall_force_columns`."""
    return ["z", "radius", FLOOR_FORCE_COLUMN] + [c for wall in side_walls for c in wall_force_columns(wall)]


def wave_steps(scene: Scene, levels: geom.SiloLevels, dt: float) -> int:
    """Steps between two pouring waves: the free-fall time from the top of the fill region to
    the expected free surface, so a wave has landed before the next one looks for free space."""
    drop = max(levels.fill_top - levels.expected_fill, scene.material.diameter)
    return max(1, round(math.sqrt(2.0 * drop / scene.gravity) / dt))


def expected_waves(n_grains: int, levels: geom.SiloLevels, area: float, d: float) -> int:
    """Waves needed if each fills the fill region to INSERT_PACKING (for progress estimates)."""
    per_wave = INSERT_PACKING * area * (levels.fill_top - d / 2) / (math.pi * d**3 / 6)
    return max(1, math.ceil(n_grains / per_wave))


def silo_context(scene: Scene, np_: int = 1) -> dict[str, Any]:
    """Template context of the silo: fill, settle, open, discharge with optional recycling."""
    geo = scene.geometry
    assert isinstance(geo, SiloGeometry)
    contact = dem_contact(scene)
    d = scene.material.diameter
    r = d / 2
    dt = contact.time_step
    n_grains = geom.expected_grain_count(geo, d, FILL_PACKING)
    levels = geom.silo_levels(geo, d, n_grains, FILL_PACKING, FILL_REGION_FACTOR)
    chunk_steps = recycle_chunk_steps(scene, n_grains, dt)
    n_chunks = max(1, math.ceil(scene.numerics.duration / (chunk_steps * dt)))
    discharge_steps = n_chunks * chunk_steps
    interval = scene.numerics.output_interval or scene.numerics.duration / DEFAULT_SNAPSHOTS
    x0, x1, y0, y1 = orifice_bounds(geo)
    # lateral limits of insertion regions: grains entirely inside the walls (not needed if periodic)
    xlo, xhi = (0.0, geo.width_x) if geo.periodic_x else (r, geo.width_x - r)
    ylo, yhi = (0.0, geo.width_y) if geo.periodic_y else (r, geo.width_y - r)
    columns = dump_columns(scene)
    if scene.wants(Output.PARTICLES_VTK):
        dump_region = None  # ParaView gets every grain
    elif scene.wants(Output.VELOCITY_PROFILES):
        dump_region = (0.0, geo.width_x, 0.0, geo.width_y, -r, geo.height)
    else:  # packing only: grains that may intersect the slab above the orifice
        dump_region = (x0 - r, x1 + r, y0 - r, y1 + r, -r, PACKING_SLAB * d + r)
    side_walls = []
    if not geo.periodic_x:
        side_walls += [{"id": "wall_x0", "plane": "xplane", "position": 0.0, "width": geo.width_y},
                       {"id": "wall_x1", "plane": "xplane", "position": geo.width_x, "width": geo.width_y}]
    if not geo.periodic_y:
        side_walls += [{"id": "wall_y0", "plane": "yplane", "position": 0.0, "width": geo.width_x},
                       {"id": "wall_y1", "plane": "yplane", "position": geo.width_y, "width": geo.width_x}]
    janssen_steps = max(JANSSEN_SNAPSHOTS, round(JANSSEN_TIME / dt))
    seeds = primes_from(10_000 + scene.seed, 3 + n_chunks)
    ctx = _common(scene, contact, "box silo discharge")
    ctx.update(
        geo=geo,
        boundary=f"{'p' if geo.periodic_x else 'f'} {'p' if geo.periodic_y else 'f'} f",
        processors=geom.processor_grid(np_, geo.width_x, geo.width_y),
        domain=(0.0, geo.width_x, 0.0, geo.width_y, levels.domain_bottom, geo.height),
        levels=levels,
        n_grains=n_grains,
        # the fill region counts grains by their centres: it must hold those resting on the
        # floor and walls (centre slightly closer than r), so it spans the whole box
        fill_box=(0.0, geo.width_x, 0.0, geo.width_y, 0.0, levels.fill_top),
        recycle_box=(xlo, xhi, ylo, yhi, levels.recycle_bottom, levels.recycle_top),
        side_walls=side_walls,
        seeds={"template": seeds[0], "distribution": seeds[1], "fill": seeds[2]},
        recycle_seeds=seeds[3:],
        wave_steps=wave_steps(scene, levels, dt),
        max_waves=MAX_WAVES,
        settle_steps=max(1, round(scene.numerics.settle_time / dt)),
        chunk_steps=chunk_steps,
        n_chunks=n_chunks,
        discharge_steps=discharge_steps,
        thermo_every=chunk_steps,
        flow_rate=scene.wants(Output.FLOW_RATE),
        flow_every=max(1, discharge_steps // FLOW_SAMPLES),
        recycling=scene.has(Effect.RECYCLING),
        dump=bool(columns),
        dump_columns=columns,
        dump_every=max(1, round(interval / dt)),
        dump_region=dump_region,
        dump_file=DUMP_FILE,
        janssen=scene.wants(Output.JANSSEN_STRESS),
        janssen_file=JANSSEN_FILE,
        janssen_columns=janssen_columns(side_walls),
        janssen_steps=janssen_steps,
        janssen_every=max(1, janssen_steps // JANSSEN_SNAPSHOTS),
    )
    return ctx


def render(template: str, context: dict[str, Any]) -> str:
    """Render ``templates/liggghts/<template>`` with ``context``."""
    return _environment().get_template(template).render(**context)


def build_deck(scene: Scene, np_: int = 1) -> Deck:
    """The deck of a silo or collision scene, its extra files and the numbers analysis needs."""
    if isinstance(scene.geometry, CollisionGeometry):
        ctx = collision_context(scene)
        text = render("collision.in.j2", ctx)
        meta = {"kind": "collision", "steps": ctx["steps"], "time_step": ctx["contact"].time_step,
                "simulated_time": ctx["steps"] * ctx["contact"].time_step}
        return Deck(text, {}, meta)
    ctx = silo_context(scene, np_)
    text = render("silo.in.j2", ctx)
    files = {}
    if ctx["recycling"]:
        files["seeds.txt"] = "\n".join(str(p) for p in ctx["recycle_seeds"]) + "\n"
    dt = ctx["contact"].time_step
    geo = scene.geometry
    waves = expected_waves(ctx["n_grains"], ctx["levels"], geo.width_x * geo.width_y, scene.material.diameter)
    before_opening = waves * ctx["wave_steps"] + ctx["settle_steps"]  # an estimate: waves vary
    if ctx["janssen"]:
        before_opening += ctx["janssen_steps"]
    meta = {
        "kind": "silo",
        "time_step": dt,
        "n_grains": ctx["n_grains"],
        "steps": before_opening + ctx["discharge_steps"],
        "simulated_time": (before_opening + ctx["discharge_steps"]) * dt,
        "discharge_time": ctx["discharge_steps"] * dt,
        "chunk_steps": ctx["chunk_steps"],
        "dump_columns": ctx["dump_columns"],
        "dump_every": ctx["dump_every"],
        "janssen": ctx["janssen"],
        "side_walls": ctx["side_walls"],  # id, plane, position and horizontal width [m] of each
        "levels": ctx["levels"].__dict__,
        "processors": ctx["processors"],
    }
    return Deck(text, files, meta)
