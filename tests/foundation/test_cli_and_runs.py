"""The command line end to end on the semi-analytic engine: exit codes, --json, --set, caching,
manifests, studies and reports. (Solver engines have their own tests in tests/liggghts, tests/fenicsx.)"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

ROOT = Path(__file__).resolve().parents[2]
SCENES = ROOT / "workflows" / "scenes"
GRAINFLOW = [sys.executable, "-m", "orchestrator.cli.main"]


def grainflow(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "CI": "1"}
    return subprocess.run([*GRAINFLOW, *args], cwd=cwd, capture_output=True, text=True, env=env, timeout=300)


def test_run_json_prints_metrics_run_dir_and_status(tmp_path):
    res = grainflow("run", str(SCENES / "couette_analytic.toml"), "--out", str(tmp_path), "--json", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout)
    run_dir = Path(out["run_dir"])
    assert out["status"] == "ok" and out["lambda"] == pytest.approx(10.0)
    assert json.loads((run_dir / "metrics.json").read_text()) == {
        k: v for k, v in out.items() if k not in ("run_dir", "status", "cached")
    }
    manifest = json.loads((run_dir / "manifest.json").read_text())
    assert manifest["status"] == "ok" and manifest["wall_seconds"] >= 0
    assert manifest["versions"]["grainflow"] and manifest["versions"]["python"]
    profile = pd.read_csv(run_dir / "profile.csv")
    assert list(profile.columns[:2]) == ["y", "u"] and profile["u"].iloc[-1] == pytest.approx(1.0)
    assert (run_dir / "figures" / "profile.png").stat().st_size > 1000


def test_same_scene_reuses_folder_and_set_makes_a_new_one(tmp_path):
    args = ("run", str(SCENES / "couette_analytic.toml"), "--out", str(tmp_path), "--json")
    first, again = (json.loads(grainflow(*args, cwd=tmp_path).stdout) for _ in range(2))
    assert first["run_dir"] == again["run_dir"] and again["cached"] is True
    changed = json.loads(grainflow(*args, "--set", "geometry.plate_velocity=0.05", cwd=tmp_path).stdout)
    assert changed["run_dir"] != first["run_dir"]
    assert changed["alpha"] == pytest.approx(first["alpha"] / 2)


def test_bad_input_exits_2_before_anything_runs(tmp_path):
    res = grainflow(
        "run", str(SCENES / "couette_analytic.toml"), "--out", str(tmp_path / "r"),
        "--set", "material.density=-1", cwd=tmp_path,
    )
    assert res.returncode == 2
    assert "material.density = -1: must be in [1, 100000] kg/m³" in res.stderr
    assert not (tmp_path / "r").exists()


def test_bad_input_with_json_prints_an_error_object(tmp_path):
    res = grainflow("run", str(tmp_path / "missing.toml"), "--json", cwd=tmp_path)
    assert res.returncode == 2
    assert json.loads(res.stdout)["status"] == "error"


def test_out_of_domain_for_the_engine_is_input_error(tmp_path):
    res = grainflow(
        "run", str(SCENES / "poiseuille_analytic.toml"), "--set", "geometry.pressure_gradient=-1e6",
        "--out", str(tmp_path), cwd=tmp_path,
    )
    assert res.returncode == 2 and "beta" in res.stderr


def test_check_json_reports_real_versions(tmp_path):
    res = grainflow("check", "--json", cwd=tmp_path)
    data = json.loads(res.stdout)
    found = {c["name"]: c for c in data["components"]}
    # `make test` installs every solver first, so a missing one is a failure here, not a skip
    # that would let solver tests pass vacuously
    assert res.returncode == 0 and data["ok"], [c for c in data["components"] if not c["found"]]
    assert found["liggghts"]["version"].startswith("3.")
    assert found["dolfinx"]["version"].startswith("0.") and found["mpi"]["version"]
    assert found["numpy"]["version"].count(".") >= 1


def test_every_subcommand_has_help(tmp_path):
    for sub in ("run", "validate", "deck", "study", "report", "check", "theory"):
        res = grainflow(sub, "--help", cwd=tmp_path)
        assert res.returncode == 0 and "Usage" in res.stdout, sub


def test_help_keeps_units_and_table_names_in_brackets(tmp_path):
    """Help texts name units as [m] and TOML tables as [fit]: they must reach the user as written."""
    contact = grainflow("theory", "contact", "--help", cwd=tmp_path).stdout
    assert "grain diameter [m]" in contact and "collision time t_c [s]" in contact
    assert "names a [fit]" in " ".join(grainflow("study", "--help", cwd=tmp_path).stdout.split())


def test_study_and_report(tmp_path):
    study = ROOT / "workflows" / "studies" / "couette_plate_velocity.toml"
    res = grainflow("study", str(study), "--out", str(tmp_path), "--json", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout)
    assert out["n_ok"] == 4 and out["n_failed"] == 0
    table = pd.read_csv(Path(out["study_dir"]) / "table.csv")
    # slower plate → thinner flowing layer → thicker static layer (thesis §5.3.3)
    static = table.sort_values("geometry.plate_velocity")["static_height"].to_numpy()
    assert all(static[:-1] >= static[1:]) and static[0] > static[-1]
    runs = [r["run_dir"] for r in out["runs"]]
    rep = grainflow("report", *runs, "--out", str(tmp_path / "report"), "--json", cwd=tmp_path)
    assert rep.returncode == 0, rep.stderr
    page = (tmp_path / "report" / "index.html").read_text()
    assert page.count('<section class="run">') == 4 and "Channel profiles: couette" in page


def test_report_refuses_a_folder_that_is_not_a_run(tmp_path):
    res = grainflow("report", str(tmp_path), "--out", str(tmp_path / "rep"), cwd=tmp_path)
    assert res.returncode == 2 and "not a grainflow run directory" in res.stderr


def test_failed_engine_is_recorded_in_manifest(tmp_path, couette):
    """An engine that crashes leaves status 'failed' with the error, its partial files, no metrics."""
    from orchestrator.errors import SolverError
    from orchestrator.execute import execute
    from orchestrator.io.rundir import RunDirectory
    from orchestrator.scene import scene_from_dict

    from .broken_engine import BrokenEngine

    scene = scene_from_dict(couette)
    with pytest.raises(SolverError, match="engine 'analytic' crashed: RuntimeError: half-way"):
        execute(scene, tmp_path, engine=BrokenEngine())
    run = RunDirectory(tmp_path, scene)
    manifest = json.loads(run.manifest_path.read_text())
    assert manifest["status"] == "failed" and "RuntimeError: half-way" in manifest["error"]
    assert (run.path / "tables" / "partial.csv").exists() and not run.metrics_path.exists()


def test_validate_shows_derived_groups_without_running(tmp_path):
    res = grainflow("validate", str(SCENES / "couette_analytic.toml"), "--json", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout)
    # Λ = H/d, ε = φ ρs g d / P0, α = U0 / sqrt(P0/ρs) from the scene's numbers
    assert out["derived"]["lambda"] == pytest.approx(5e-3 / 5e-4)
    assert out["derived"]["eps"] == pytest.approx(0.6 * 2500 * 9.81 * 5e-4 / 1000)
    assert out["derived"]["alpha"] == pytest.approx(0.1 / (1000 / 2500) ** 0.5)
    assert out["run_dir_name"].startswith("couette_analytic-") and not list(tmp_path.iterdir())


def test_analytic_poiseuille_names_its_variants_like_the_fenicsx_engine(tmp_path):
    """One set of reference names (orchestrator.theory.channel): β = 1 is beyond the thesis
    variant's asymptote, so it is 'thesis_undefined', as the fenicsx engine reports it."""
    res = grainflow("run", str(SCENES / "poiseuille_analytic.toml"), "--out", str(tmp_path), "--json",
                    cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    out = json.loads(res.stdout)
    assert "beta = 1.0 is outside" in out["thesis_undefined"] and "u_max_thesis" not in out
    assert out["flows_consistent"] is True and out["u_max"] == out["u_max_consistent"] > 0.0
    profile = pd.read_csv(Path(out["run_dir"]) / "profile.csv")
    assert profile["u"].max() == pytest.approx(out["u_max"], rel=1e-6)
    assert not (Path(out["run_dir"]) / "profile_thesis.csv").exists()


def test_validate_prints_units_beside_the_derived_values(tmp_path):
    text = grainflow("validate", str(SCENES / "silo_small.toml"), cwd=tmp_path).stdout
    lines = {line.split()[0]: line for line in text.splitlines()[1:]}
    assert lines["grain_grain.kn"].endswith("[N/m]") and lines["time_step"].endswith("[s]")
    assert lines["grain_grain.gamma_n"].endswith("[1/s]") and lines["grain_mass"].endswith("[kg]")
    assert lines["dt_over_tc"].endswith("(dimensionless)")
    out = json.loads(grainflow("validate", str(SCENES / "silo_small.toml"), "--json", cwd=tmp_path).stdout)
    assert out["units"]["grain_wall.kn"] == "N/m" and out["units"]["dt_over_tc"] == "1"
    assert len(out["units"]) == 18 and all(out["units"].values())  # every derived value has its unit


@pytest.mark.parametrize("command", [
    ("run", str(SCENES / "couette_analytic.toml"), "--out", "{file}"),  # --out is an existing file
    ("run", str(SCENES / "couette_analytic.toml"), "--out", "/sys/grainflow-results"),  # not writable, even as root
    ("report", "{run}", "--out", "{file}"),
    ("run", "--no-such-option"),  # a usage error is one JSON object too
])
def test_path_and_usage_errors_are_a_message_and_exit_2_never_a_traceback(tmp_path, command):
    existing_file = tmp_path / "a-file"
    existing_file.write_text("")
    run_dir = json.loads(grainflow("run", str(SCENES / "couette_analytic.toml"), "--out", str(tmp_path / "r"),
                                   "--json", cwd=tmp_path).stdout)["run_dir"]
    args = [a.format(file=existing_file, run=run_dir) for a in command]
    for as_json in (False, True):
        res = grainflow(*args, *(["--json"] if as_json else []), cwd=tmp_path)
        assert res.returncode == 2 and "Traceback" not in res.stderr, res.stderr
        if as_json:
            out = json.loads(res.stdout)
            assert out["status"] == "error" and out["exit_code"] == 2 and out["error"]
        else:
            assert "rror" in res.stderr and not res.stdout


def test_report_overlays_the_reference_it_promises():
    """report/compare.py promises: Couette, or the consistent Poiseuille variant; none for the inlet."""
    from orchestrator.report.compare import semi_analytic_profile
    from orchestrator.scene import load_scene
    from orchestrator.theory.poiseuille import solve_poiseuille

    y, u = semi_analytic_profile(load_scene(SCENES / "poiseuille_analytic.toml"))
    consistent = solve_poiseuille(1.0, 20.0, "consistent")  # the scene's β = 1, Λ = 20
    assert u == pytest.approx(consistent.velocity(y), rel=1e-12, abs=1e-15)
    assert semi_analytic_profile(load_scene(SCENES / "channel_fenicsx.toml")) is None
