"""Bad input through the command line: each case exits 2 with one message naming the field (or the
file), the value and what is allowed, never a traceback, and leaves the results folder empty."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
import tomli_w

from orchestrator.scene.feasibility import MAX_DEM_STEPS, MAX_GRAIN_STEPS

ROOT = Path(__file__).resolve().parents[2]
SCENES = ROOT / "workflows" / "scenes"
SILO = SCENES / "silo_small.toml"


def grainflow(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    env = {**os.environ, "CI": "1"}
    return subprocess.run([sys.executable, "-m", "orchestrator.cli.main", *args], cwd=cwd,
                          capture_output=True, text=True, env=env, timeout=120)


def refused(res: subprocess.CompletedProcess, *expected: str) -> str:
    """Assert a clean refusal (exit 2, no traceback) whose message holds every ``expected``."""
    assert res.returncode == 2, (res.returncode, res.stdout, res.stderr)
    assert "Traceback" not in res.stderr + res.stdout
    for text in expected:
        assert text in res.stderr, res.stderr
    return res.stderr


def run_silo(tmp_path: Path, *settings: str) -> str:
    """`grainflow run silo_small --set ...` must be refused before a results folder exists."""
    out = tmp_path / "results"
    args = [arg for setting in settings for arg in ("--set", setting)]
    res = grainflow("run", str(SILO), "--out", str(out), *args, cwd=tmp_path)
    assert res.returncode == 2 and not out.exists(), (res.stderr, list(out.rglob("*")) if out.exists() else [])
    return refused(res)


# --------------------------------------------------------------------------- strict types
@pytest.mark.parametrize(
    ("setting", "expected"),
    [
        ('geometry.n_grains="300"', "geometry.n_grains = '300': must be an integer in [1, 10000000], not a string"),
        ("geometry.n_grains=300.0", "geometry.n_grains = 300.0: must be an integer in [1, 10000000], not a float"),
        ("seed=true", "seed = True: must be an integer in [0, 1000000000], not a boolean"),
        ('geometry.periodic_x="yes"', "geometry.periodic_x = 'yes': must be true or false (a TOML boolean, unquoted), not a string"),
        ("geometry.periodic_y=1", "geometry.periodic_y = 1: must be true or false"),
        ('material.diameter="5e-4"', "material.diameter = '5e-4': must be a number in [1e-06, 1] m, not a string"),
        ("material.friction=false", "material.friction = False: must be a number in [0, 10], not a boolean"),
        ("name=12", "name = 12: must be a string, not an integer"),
    ],
)
def test_types_are_not_coerced(tmp_path, setting, expected):
    assert expected in run_silo(tmp_path, setting)


def test_integers_are_fine_where_floats_belong(tmp_path):
    res = grainflow("validate", str(SILO), "--set", "geometry.height=1", "--set", "numerics.duration=1",
                    cwd=tmp_path)
    assert res.returncode == 0, res.stderr


# --------------------------------------------------------------------------- bounds
@pytest.mark.parametrize(
    ("setting", "expected"),
    [
        ("material.stiffness=1e300", "material.stiffness = 1e+300: must be in [1e-06, 1e+12] N/m"),
        ("geometry.height=1e300", "geometry.height = 1e+300: must be in [1e-06, 1000] m"),
        ("geometry.height=-1", "geometry.height = -1: must be in [1e-06, 1000] m"),
        ("material.density=nan", "material.density = nan: must be in [1, 100000] kg/m³"),
        ("numerics.duration=inf", "numerics.duration = inf: must be in (0, 10000] s"),
        ("seed=2147483647", "seed = 2147483647: must be an integer in [0, 1000000000]"),
        ("material.contact_time=1e-300", "material.contact_time = 1e-300: must be in [1e-09, 1] s"),
        ("gravity=0", "gravity = 0: must be in [0.001, 1000] m/s²"),
    ],
)
def test_numbers_outside_what_the_engines_can_do(tmp_path, setting, expected):
    assert expected in run_silo(tmp_path, setting)


def test_explicit_time_step_of_five_contact_times(tmp_path):
    message = run_silo(tmp_path, "numerics.time_step=1e-3")  # t_c = 2e-4 s
    assert "numerics.time_step = 0.001 s: velocity Verlet is unstable for dt >= 0.0001224 s" in message
    assert "must be in [1e-12, 0.0001224) s" in message


def test_astronomical_grain_count(tmp_path):
    message = run_silo(tmp_path, "material.diameter=1e-6", "material.contact_time=1e-9")
    assert "geometry: the box holds 4.5e+11 grain volumes d³" in message and "at most 1e+08" in message


def test_astronomical_step_count(tmp_path):
    # t_c = 1e-8 s: dt = 2e-10 s for 0.05 s of pouring and 0.23 s of settling and discharge
    message = run_silo(tmp_path, "material.contact_time=1e-8")
    assert "numerics.duration = 0.2 s: about 1.4e+09 time steps (dt = 2e-10 s" in message
    assert f"at most {MAX_DEM_STEPS:.0e} allowed" in message


def test_too_much_work(tmp_path):
    # 2e5 grains × 1.1e7 steps (dt = 4e-8 s, 0.2 s of pouring, 0.23 s more) = 2.2e12 grain-steps
    message = run_silo(tmp_path, "material.contact_time=2e-6", "geometry.height=0.2",
                       "geometry.n_grains=200000", "geometry.width_x=0.05", "geometry.width_y=0.05")
    assert "grain-steps" in message and f"at most {MAX_GRAIN_STEPS:.0e}" in message


def test_long_dem_run(tmp_path):
    assert "numerics.settle_time + numerics.duration = 0.03 + 10000 s: a DEM run may simulate at most 10 s" \
        in run_silo(tmp_path, "numerics.duration=1e4")


def test_output_sampling_is_bounded(tmp_path):
    # an interval of 1e4 s wrote `dump every 5000000000` (beyond LIGGGHTS's 32-bit integers)
    assert "numerics.output_interval = 10000 s: must not exceed numerics.duration = 0.2 s" \
        in run_silo(tmp_path, "numerics.output_interval=1e4")
    message = run_silo(tmp_path, "numerics.output_interval=1e-9")
    assert "numerics.output_interval = 1e-09 s: 2e+08 samples over numerics.duration = 0.2 s" in message
    assert "at most 1e+05 allowed, i.e. an interval of at least 2e-06 s" in message


def test_orifice_wider_than_the_box_gets_one_message(tmp_path):
    message = run_silo(tmp_path, "geometry.orifice_x=0.01")
    assert "geometry.orifice_x = 0.01 m: must be in (0.0005, 0.006] m" in message
    assert "orifice_center" not in message  # the centre's interval [0.005, 0.001] would be empty


# --------------------------------------------------------------------------- files
@pytest.mark.parametrize(
    ("content", "expected"),
    [
        (bytes(range(256)), "not UTF-8 text (byte 0x80 at offset 128)"),
        ('name = "silo_é"\n'.encode("latin-1"), "not UTF-8 text (byte 0xe9 at offset 13)"),
        ('name = "silo"\n'.encode("utf-16"), "not UTF-8 text (byte 0xff at offset 0)"),
        (b"name = \n", "not valid TOML"),
    ],
    ids=["binary", "latin-1", "utf-16", "broken-toml"],
)
def test_unreadable_scene_files(tmp_path, content, expected):
    path = tmp_path / "scene.toml"
    path.write_bytes(content)
    refused(grainflow("validate", str(path), cwd=tmp_path), f"scene file {path}: {expected}")


def test_directory_as_scene(tmp_path):
    refused(grainflow("run", str(tmp_path), "--out", str(tmp_path / "r"), cwd=tmp_path),
            f"scene file {tmp_path}: is a directory; give a .toml file")


def _study(tmp_path: Path, **fields) -> Path:
    path = tmp_path / "study.toml"
    path.write_text(tomli_w.dumps({"name": "s", "scene": str(SCENES / "couette_analytic.toml"), **fields}))
    return path


def test_study_whose_scene_is_a_directory(tmp_path):
    path = _study(tmp_path, scene=str(tmp_path))
    refused(grainflow("study", str(path), "--out", str(tmp_path / "r"), cwd=tmp_path),
            f"study {path}: scene = '{tmp_path}'", "is a directory")
    assert not (tmp_path / "r").exists()


def test_empty_sweep_list_runs_nothing_and_says_so(tmp_path):
    path = _study(tmp_path, sweep={"geometry.plate_velocity": []})
    refused(grainflow("study", str(path), "--out", str(tmp_path / "r"), cwd=tmp_path),
            "sweep.geometry.plate_velocity = []: give at least one value")
    assert not (tmp_path / "r").exists()


def test_unquoted_dotted_sweep_key_is_not_a_table_replacing_the_section(tmp_path):
    path = tmp_path / "study.toml"
    path.write_text(f'name = "s"\nscene = "{SCENES / "couette_analytic.toml"}"\n'
                    "[sweep]\ngeometry.plate_velocity = [0.1, 0.2]\n")
    refused(grainflow("study", str(path), "--out", str(tmp_path / "r"), cwd=tmp_path),
            "sweep.geometry: a table, not a list of values")


def test_study_fields_are_strict(tmp_path):
    path = _study(tmp_path, executor={"workers": "2"})
    refused(grainflow("study", str(path), cwd=tmp_path),
            "executor.workers = '2': must be an integer in [1, 4096], not a string")
