"""The native kernels against real LIGGGHTS 3.8 runs of the same contacts, where tangential
compliance, rotation and the orifice's edges matter: oblique impacts (sticking and sliding) on a
wall and between grains, and a grain tipping over the orifice's edge and corner of the floor mesh
the LIGGGHTS engine writes. The decks are small hand-written LIGGGHTS inputs; both engines start
from the same state and integrate the same number of steps."""

from __future__ import annotations

import math
import shutil
import subprocess
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from orchestrator.analysis.silo import orifice_bounds
from orchestrator.engines.liggghts.geometry import write_silo_meshes
from orchestrator.engines.native.system import DemSystem, PairLaw, Wall
from orchestrator.scene.derived import dem_contact

from .conftest import D, MASS, R, T_C, floor_grain, law, requires_liggghts, scene

pytestmark = requires_liggghts

_HEADER = """atom_style granular
atom_modify map array
boundary f f f
newton off
communicate single vel yes
units si
region domain block {domain} units box
create_box 2 domain
neighbor {skin} bin
neigh_modify delay 0
{law}
fix m_mu all property/global coefficientFriction peratomtypepair 2 {mu} {mu} {mu} {mu}
fix m_mur all property/global coefficientRollingFriction peratomtypepair 2 {mur} {mur} {mur} {mur}
pair_style gran model {model} tangential history{rolling}
pair_coeff * *
timestep {dt}
"""
_HOOKE = """fix m_kn all property/global kn peratomtypepair 2 {kn_gg} {kn_gw} {kn_gw} {kn_gw}
fix m_kt all property/global kt peratomtypepair 2 {kt_gg} {kt_gw} {kt_gw} {kt_gw}
fix m_gn all property/global gamman peratomtypepair 2 {gn} {gn} {gn} {gn}
fix m_gt all property/global gammat peratomtypepair 2 0 0 0 0"""
_HERTZ = """fix m_E all property/global youngsModulus peratomtype {E} {E}
fix m_nu all property/global poissonsRatio peratomtype {nu} {nu}
fix m_e all property/global coefficientRestitution peratomtypepair 2 {e} {e} {e} {e}"""
_ATOMS = """{walls}
{atoms}
set type 1 diameter {d} density 2500
{velocities}
fix integrate all nve/sphere
variable a equal vx[1]
variable b equal vz[1]
variable c equal omegay[1]
variable e equal x[1]
variable f equal z[1]
fix out all print {steps} "${{a}} ${{b}} ${{c}} ${{e}} ${{f}}" file out.txt screen no
run {steps}
"""


def _liggghts(folder: Path, deck: str) -> np.ndarray:
    """Run ``deck`` in ``folder``; the last (vx, vz, ωy, x, z) of grain 1."""
    (folder / "in.deck").write_text(deck)
    subprocess.run([shutil.which("liggghts"), "-in", "in.deck", "-echo", "none", "-nocite", "-log", "none"],
                   cwd=folder, check=True, capture_output=True)
    return np.loadtxt(folder / "out.txt", comments="#", ndmin=2)[-1]


def _native(system: DemSystem, steps: int) -> np.ndarray:
    system.run(steps)
    return np.array([system.v[0, 0], system.v[0, 2], system.w[0, 1], system.x[0, 0], system.x[0, 2]])


@pytest.mark.parametrize("model,mu_roll,spin", [("hooke/stiffness", 0.0, 0.0), ("hertz", 0.0, 0.0),
                                                ("hooke/stiffness", 0.1, 500.0), ("hertz", 0.1, -500.0)],
                         ids=["hooke", "hertz", "hooke rolling cdt", "hertz rolling cdt"])
@pytest.mark.parametrize("target", ["wall", "grain"])
@pytest.mark.parametrize("theta", [10, 20, 45])
def test_oblique_impact_matches_liggghts(tmp_path, target, theta, model, mu_roll, spin):
    """µ = 0.1, e_n = 0.885, rotation; hooke/stiffness with k_t = 2/7 k_n, or hertz with E = 5e8 Pa,
    ν = 0.3 (t_c ≈ 22 µs at a wall; the run lasts 40 µs). With hooke 10° sticks (the tangential
    spring reverses the slip), 20° is near the transition, 45° slides. With rolling friction
    (``cdt``, µ_r = 0.1) the grain also spins at ±500 rad/s before the impact. Measured agreement:
    2e-15 relative (hooke), below 1e-9 (hertz)."""
    mu, dt = 0.1, T_C / 100
    if model == "hertz":
        gg = gw = replace(PairLaw.hertz(5e8, 0.3, 0.885, mu, True), rolling=mu_roll)
        law_text = _HERTZ.format(E=5e8, nu=0.3, e=0.885)
    else:
        gg, gw = replace(law(0.885, MASS / 2, mu), rolling=mu_roll), replace(law(0.885, MASS, mu), rolling=mu_roll)
        law_text = _HOOKE.format(kn_gg=gg.kn, kn_gw=gw.kn, kt_gg=gg.kt, kt_gw=gw.kt, gn=gg.gamma_n)
    vn, vt = 0.2 * math.cos(math.radians(theta)), 0.2 * math.sin(math.radians(theta))
    gap = 0.25 * T_C * vn
    if target == "wall":  # the second grain waits far away: both decks hold two atoms
        x, v, wall_z = [[0, 0, R + gap], [3 * D, 0, 2 * D]], [[vt, 0, -vn], [0, 0, 0]], 0.0
    else:
        x, v, wall_z = [[0, 0, R + gap / 2], [0, 0, -(R + gap / 2)]], [[vt, 0, -vn], [0, 0, 0]], -3.8 * D
    steps = math.ceil((gap / vn + (4.0 if model == "hertz" else 1.5) * T_C) / dt)
    deck = _HEADER.format(domain="-0.002 0.002 -0.002 0.002 -0.002 0.002", skin=D / 4, law=law_text, model=model,
                          mu=mu, mur=mu_roll, rolling=" rolling_friction cdt" if mu_roll else "", dt=dt)
    deck += _ATOMS.format(
        walls=f"fix wall all wall/gran model {model} tangential history{' rolling_friction cdt' if mu_roll else ''} "
              f"primitive type 2 zplane {wall_z!r}",
        atoms="\n".join(f"create_atoms 1 single {p[0]!r} {p[1]!r} {p[2]!r} units box" for p in x), d=D,
        velocities="\n".join(f"set atom {i + 1} vx {u[0]!r} vy 0 vz {u[2]!r}" for i, u in enumerate(v))
        + f"\nset atom 1 omegax 0 omegay {spin!r} omegaz 0",
        steps=steps)
    liggghts = _liggghts(tmp_path, deck)
    system = DemSystem(x=np.array(x, float), v=np.array(v, float), w=np.array([[0.0, spin, 0.0], [0.0, 0.0, 0.0]]),
                       radius=R, mass=MASS, grain_grain=gg, grain_wall=gw, dt=dt, skin=D / 4,
                       walls=[Wall.plane(2, wall_z)], rotation=True)
    native = _native(system, steps)
    assert native[:3] == pytest.approx(liggghts[:3], rel=1e-9, abs=1e-12 * np.abs(liggghts[:3]).max())


@pytest.mark.parametrize("offset", [(-0.1, None), (0.05, None), (0.3, None), (0.02, 0.02), (0.3, 0.3)],
                         ids=["outside the edge", "just inside the edge", "inside the edge",
                              "just inside the corner", "inside the corner"])
def test_grain_on_the_orifice_edge_and_corner_matches_the_liggghts_floor_mesh(tmp_path, offset):
    """A grain released at rest with its centre ``offset`` × R inside the orifice's edge x = x0 (or
    its corner) of silo_small's floor, µ = 0.5, gravity, rotation, 0.01 s: rests, or tips into the
    orifice, as on LIGGGHTS's floor mesh (edge and vertex contacts)."""
    silo = scene("silo_small_native")
    geo = silo.geometry
    write_silo_meshes(geo, D, tmp_path)
    x0, _, y0, y1 = orifice_bounds(geo)
    ox, oy = offset
    start = (x0 + ox * R, 0.5 * (y0 + y1) if oy is None else y0 + oy * R, R - 2.5e-9)
    contact = dem_contact(silo)
    gg, gw = contact.grain_grain, contact.grain_wall
    dt, steps = contact.time_step, 2500
    law_text = _HOOKE.format(kn_gg=gg.kn, kn_gw=gw.kn, kt_gg=gg.kt, kt_gw=gw.kt, gn=gg.gamma_n)
    deck = _HEADER.format(domain=f"0 {geo.width_x!r} 0 {geo.width_y!r} {-6 * D!r} {geo.height!r}", skin=D / 4,
                          law=law_text, model="hooke/stiffness", mu=0.5, mur=0.0, rolling="", dt=dt)
    deck += _ATOMS.format(
        walls="fix gravity all gravity 9.81 vector 0 0 -1\nfix floor all mesh/surface file floor.stl type 2\n"
              "fix walls all wall/gran model hooke/stiffness tangential history mesh n_meshes 1 meshes floor",
        atoms=f"create_atoms 1 single {start[0]!r} {start[1]!r} {start[2]!r} units box", d=D, velocities="",
        steps=steps)
    liggghts = _liggghts(tmp_path, deck)
    native = _native(floor_grain(start), steps)
    # the floor mesh's triangle geometry and the native edge segments differ by round-off only;
    # tolerances are 1e-7 of each quantity's scale (0.05 m/s, 200 rad/s, d)
    scale = np.array([0.05, 0.05, 200.0, D, D])
    assert np.all(np.abs(native - liggghts) <= 1e-7 * scale), (native, liggghts)
