"""The thesis's 2-D inlet channel (§4.4, Figs 4.5–4.6) on DOLFINx: Taylor–Hood, backward Euler."""

from __future__ import annotations

import shutil
from typing import Any

import numpy as np
import pandas as pd
import pytest

from orchestrator.engines.fenicsx.channel2d import ramp
from orchestrator.errors import InputError, SolverError
from orchestrator.scene import Scene, load_scene, scene_from_dict, scene_to_dict

from .conftest import SCENES

#: P2 contains the parabola, and P1 the linear pressure: the steady discrete solution is the exact
#: Poiseuille flow, so the only errors left are the undecayed transient (the slowest symmetric,
#: flux-free Stokes mode decays like e^(-80 t*/Re); < 1e-12 after 80 H/U at Re = 100) and the
#: Newton tolerance (1e-10 F_ref). 1e-6 leaves margin for both.
POISEUILLE_TOLERANCE = 1e-6
#: ∫ q ∇·u = 0 holds for q = 1 (in P1): flux in = flux out to the linear solve's round-off
MASS_TOLERANCE = 1e-10
#: the thesis's gammaMin = 1e-5 s⁻¹ (Annex A listing), the shear rate below which its η is constant
THESIS_GAMMA_MIN = 1e-5
#: I0 of glass beads (docs/physics.md §3.1): µ(I) is rate-independent for I ≪ I0
I0 = 0.279


def inlet_scene(name: str, *, geometry: dict[str, Any] | None = None, rheology: dict[str, Any] | None = None,
                regularisation: dict[str, Any] | None = None, **numerics: Any) -> Scene:
    """A shipped inlet-channel scene with overrides, section by section."""
    raw = scene_to_dict(load_scene(SCENES / f"{name}.toml"))
    raw["geometry"].update(geometry or {})
    raw["rheology"].update(rheology or {})
    raw["numerics"].update(numerics)
    raw["numerics"]["regularisation"].update(regularisation or {})
    return scene_from_dict(raw)


def outlet_profile(result: Any) -> pd.DataFrame:
    return pd.read_csv(result.run_dir / "profile.csv")


# --------------------------------------------------------------------------- Newtonian (Fig. 4.5)
def test_newtonian_re100_outlet_is_poiseuille_and_mass_is_conserved(run_scene) -> None:
    result = run_scene(inlet_scene("channel_newtonian_fenicsx"))
    m = result.metrics
    assert m["converged"] and m["reynolds"] == pytest.approx(100.0)
    assert m["outlet_l2_error"] < POISEUILLE_TOLERANCE
    assert m["probe_l2_error"] < POISEUILLE_TOLERANCE and m["probe_x"] == 2.5
    assert m["mass_balance_error"] < MASS_TOLERANCE
    assert m["flux_in"] == pytest.approx(2.0 / 3.0, rel=1e-12)  # ∫ 4y(1-y) dy
    profile = outlet_profile(result)
    assert list(profile.columns) == ["y", "u"] and profile["y"].iloc[-1] == 1.0
    assert (result.run_dir / "figures" / "profile.png").exists()
    assert not (result.run_dir / "work" / "fields.xdmf").exists()  # 'fields' not asked for


@pytest.mark.parametrize("viscosity, reynolds", [(3.0, 500.0), (1.5, 1000.0)])
def test_newtonian_high_re_outlet_is_poiseuille(run_scene, viscosity, reynolds) -> None:
    """Slowest mode e^(-80 t*/Re): 400 H/U (Re 500) and 800 H/U (Re 1000) leave < 1e-12.
    Cheap (≈ 2 s each: 40 large implicit steps), so not marked slow."""
    scene = inlet_scene("channel_newtonian_fenicsx", rheology={"viscosity": viscosity},
                        duration=0.8 * reynolds, time_step=0.02 * reynolds)
    m = run_scene(scene).metrics
    assert m["reynolds"] == pytest.approx(reynolds)
    assert m["outlet_l2_error"] < POISEUILLE_TOLERANCE and m["mass_balance_error"] < MASS_TOLERANCE


def test_fields_written_at_output_times(run_scene) -> None:
    scene = scene_from_dict({**scene_to_dict(inlet_scene("channel_newtonian_fenicsx", duration=8.0,
                                                         output_interval=4.0)),
                             "outputs": ["profile", "fields"]})
    result = run_scene(scene)
    xdmf = (result.run_dir / "work" / "fields.xdmf").read_text()
    for name in ("u", "p", "shear_rate", "eta"):
        assert f'Name="{name}"' in xdmf
    assert xdmf.count("/Function/u/") == 2  # t = 4 s and 8 s, not every step
    assert result.metrics["time_steps"] == 4


# --------------------------------------------------------------------------- µ(I) (Fig. 4.6)
def test_mu_i_channel_scene_converges_fast_and_conserves_mass(run_scene) -> None:
    m = run_scene(inlet_scene("channel_fenicsx")).metrics
    assert m["converged"] and m["time_steps"] == 40 and m["wall_time"] < 60.0
    assert m["mass_balance_error"] < MASS_TOLERANCE
    assert m["outlet_peak_to_mean"] < 1.1  # a plug: 1.5 for the inflow parabola
    assert m["pressure_floor_area_fraction"] == 0.0  # P0 = 1000 Pa: P stays near P0


def test_fig_4_6_flattening_is_the_gamma_min_crossover(run_scene) -> None:
    """Fig. 4.6's trend, in its own setting: U_max "suffisamment faible" (Annex A: U_max = 1e-5 m/s)
    against the thesis's gammaMin = 1e-5 s⁻¹, here δ of the sqrt form (δ* = γ_min H/U_max, H = 1 m).
    Below γ_min the viscosity is the constant µs P/γ_min (parabola, 1.5); above it the law is
    plastic (plug). I < 1e-5 and ρU²/P0 < 1e-7: neither the rate dependence of µ(I) nor inertia
    plays any part, and the flow is quasi-static (one 8 s step gives the 40-step profile to 1e-4)."""
    flatness = {}
    for u_max in (2e-6, 1e-5, 1e-4):
        m = run_scene(inlet_scene("channel_fenicsx", geometry={"inflow_velocity": u_max},
                                  regularisation={"delta": THESIS_GAMMA_MIN * 1.0 / u_max},
                                  time_step=8.0)).metrics
        assert m["converged"] and m["mass_balance_error"] < MASS_TOLERANCE
        assert m["max_inertial_number"] < 1e-5 and m["inertia_number"] < 1e-7
        flatness[u_max] = m["outlet_peak_to_mean"]
    assert flatness[2e-6] > 1.4                      # nearly the Newtonian parabola
    assert flatness[2e-6] - flatness[1e-5] > 0.1     # measured 1.443 → 1.198 → 1.080
    assert flatness[1e-5] - flatness[1e-4] > 0.05
    assert flatness[1e-4] < 1.1                      # a plug


def test_mu_i_plug_unflattens_as_the_inertial_number_grows(run_scene) -> None:
    """With δ far below the shear rates (δ* = 1e-2), the outlet is a plug. While I ≪ I0 the friction
    is rate-independent and the dimensionless problem does not change with U_max (0.25 and 1 m/s
    agree); at 2 m/s I reaches ≈ 0.1, µ(I) at the walls exceeds µs, the plug narrows and the
    profile is LESS flat (inertia, ρU²/P0 = 6, adds only 0.003 of the 0.014: docs/fenicsx.md).
    The opposite of Fig. 4.6, whose flattening is the γ_min crossover (test above)."""
    runs = {u_max: run_scene(inlet_scene("channel_fenicsx", geometry={"inflow_velocity": u_max})).metrics
            for u_max in (0.25, 1.0, 2.0)}
    for m in runs.values():
        assert m["converged"] and m["mass_balance_error"] < MASS_TOLERANCE
    flatness = {u: m["outlet_peak_to_mean"] for u, m in runs.items()}
    assert flatness[0.25] == pytest.approx(flatness[1.0], abs=2e-3)
    assert flatness[2.0] > flatness[1.0] + 1e-2
    assert all(1.0 < f < 1.1 for f in flatness.values())
    inertial = [runs[u]["max_inertial_number"] for u in (0.25, 1.0, 2.0)]
    assert inertial == sorted(inertial) and inertial[-1] < I0


def test_thesis_divergence_runs_and_differs_from_full(run_scene) -> None:
    """η∇²u (eq. 4.8) against ∇·(2ηD). From rest the thesis form does not converge below δ ≈ 0.45
    on this mesh, so both run at δ = 1 (units U/H) for 2 s."""
    kwargs = dict(regularisation={"delta": 1.0}, duration=2.0)
    full = run_scene(inlet_scene("channel_fenicsx", **kwargs))
    thesis = run_scene(inlet_scene("channel_fenicsx", stress_divergence="thesis", **kwargs))
    assert thesis.metrics["converged"] and thesis.metrics["stress_divergence"] == "thesis"
    assert thesis.metrics["mass_balance_error"] < MASS_TOLERANCE
    u_full, u_thesis = outlet_profile(full)["u"].to_numpy(), outlet_profile(thesis)["u"].to_numpy()
    difference = np.sqrt(np.mean((u_thesis - u_full) ** 2) / np.mean(u_full**2))
    assert difference > 0.05
    assert thesis.metrics["outlet_peak_to_mean"] > full.metrics["outlet_peak_to_mean"] + 0.1


def test_pressure_going_to_zero_is_held_by_the_floor(run_scene) -> None:
    """ρU²/P0 = 54 (U_max = 6 m/s): forming the plug lowers the momentum flux, which costs more
    pressure than the friction builds, so the solved P0 + p falls below zero over part of the
    channel; there P* = floor (1e-3), µ(I)P* → 0 and I stays finite. From rest this case needs the
    inflow ramp (10 steps): switched on at once, or ramped over 5 steps, step 1 does not converge."""
    result = run_scene(inlet_scene("channel_fenicsx", geometry={"inflow_velocity": 6.0},
                                   time_step=0.05, duration=1.0, inflow_ramp_time=0.5))
    m = result.metrics
    assert m["converged"] and m["inertia_number"] == pytest.approx(54.0)
    assert m["min_pressure"] < 0.0 < m["pressure_floor"] == 1e-3
    assert 0.1 < m["pressure_floor_area_fraction"] < 0.6        # measured 0.32
    assert 1.0 < m["max_inertial_number"] < 1e2                  # measured 3.2: large, but finite
    assert m["mass_balance_error"] < MASS_TOLERANCE
    assert np.all(np.isfinite(outlet_profile(result)["u"]))


def test_newton_divergence_is_a_solver_error_with_history(run_scene, tmp_path) -> None:
    """ρU²/P0 = 24 from rest, switched on at once: the first step's line search fails; nothing is
    written."""
    with pytest.raises(SolverError, match="time step 1/") as info:
        run_scene(inlet_scene("channel_fenicsx", geometry={"inflow_velocity": 4.0}, duration=0.4))
    assert "|F|" in info.value.log_tail
    run_dir = next(p for p in (tmp_path / "results").iterdir() if p.is_dir())  # not catalogue.sqlite
    assert not (run_dir / "profile.csv").exists()


@pytest.mark.parametrize("override, message", [
    ({"time_step": None}, "time_step"),
    ({"element_degree": 1}, "Taylor–Hood"),
    ({"inflow_ramp_time": 100.0}, "inflow_ramp_time"),
])
def test_bad_inlet_input_refused(run_scene, override, message) -> None:
    with pytest.raises(InputError, match=message):
        run_scene(inlet_scene("channel_newtonian_fenicsx", **override))


def test_inflow_ramp_is_smooth_from_zero_to_one() -> None:
    assert [ramp(t, 2.0) for t in (0.0, 1.0, 2.0, 3.0)] == pytest.approx([0.0, 0.5, 1.0, 1.0])
    assert ramp(0.0, 0.0) == 1.0  # no ramp: full inflow from the first step


@pytest.mark.mpi
@pytest.mark.skipif(shutil.which("mpirun") is None, reason="mpirun not installed")
def test_two_processes_agree_with_one(run_scene) -> None:
    def make() -> Scene:
        return inlet_scene("channel_fenicsx", duration=1.0)

    serial = run_scene(make())
    parallel = run_scene(make(), np=2)
    assert parallel.metrics["mpi_processes"] == 2 and parallel.metrics["converged"]
    difference = np.max(np.abs(outlet_profile(parallel)["u"] - outlet_profile(serial)["u"]))
    assert difference < 1e-7  # Newton stops at 1e-9 F_ref, not at the same iterate bit for bit
    assert parallel.metrics["mass_balance_error"] < MASS_TOLERANCE
