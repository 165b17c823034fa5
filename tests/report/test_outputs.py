"""Output hygiene on real runs: shortest round-trip numbers, one time column in flow.csv, a unit
for every metric, a ParaView time series with physical times, the FEM fields' scales."""

from __future__ import annotations

import csv
import json
import math
import shutil
from xml.etree import ElementTree

import numpy as np
import pandas as pd
import pytest

from orchestrator.execute import execute
from orchestrator.io.atomic import csv_text, to_json
from orchestrator.io.dump import write_pvd
from orchestrator.paths import SCENES
from orchestrator.report.units import metric_unit, scene_field_unit
from orchestrator.scene import load_scene

requires_liggghts = pytest.mark.skipif(shutil.which("liggghts") is None, reason="liggghts not installed")


def test_csv_and_json_numbers_are_the_shortest_text_that_reads_back():
    values = [0.6, 0.1 + 0.2, 1e-300, 2.5e-4, 123456789.123456789, -0.0]
    values += list(np.random.default_rng(7).normal(size=200) * 10.0 ** np.arange(-100, 100))
    text = csv_text(pd.DataFrame({"x": values}))
    cells = text.splitlines()[1:]
    assert cells[:2] == ["0.6", "0.30000000000000004"]
    assert [float(c) for c in cells] == values
    assert all(c == repr(float(v)) for c, v in zip(cells, values))  # float(): numpy 2 reprs np.float64(...)
    assert to_json({"phi": 0.6}) == '{\n  "phi": 0.6\n}\n'


def test_study_table_has_no_17_digit_artefacts(results):
    rows = list(csv.reader((results.study / "table.csv").read_text().splitlines()))
    numbers = [cell for row in rows[1:] for cell in row if _is_float(cell)]
    assert numbers and all(repr(float(c)) == c for c in numbers if "." in c or "e" in c)
    assert "0.0100000000000000002" not in (results.study / "table.csv").read_text()


def _is_float(text: str) -> bool:
    try:
        float(text)
    except ValueError:
        return False
    return True


def test_pvd_lists_files_with_their_times(tmp_path):
    pvd = write_pvd(tmp_path / "grains.pvd", [(0.0, "a.vtp"), (0.005, "b.vtp"), (0.01, "c.vtp")])
    sets = ElementTree.parse(pvd).getroot().find("Collection").findall("DataSet")
    assert [(float(s.get("timestep")), s.get("file")) for s in sets] == [(0.0, "a.vtp"), (0.005, "b.vtp"), (0.01, "c.vtp")]
    with pytest.raises(ValueError, match="increasing"):
        write_pvd(tmp_path / "bad.pvd", [(0.01, "a.vtp"), (0.0, "b.vtp")])
    with pytest.raises(ValueError, match="finite"):
        write_pvd(tmp_path / "bad.pvd", [(math.nan, "a.vtp")])


def test_flow_table_has_one_time_column_since_the_opening(silo_run):
    scene, result = silo_run
    flow = pd.read_csv(result.run_dir / "tables" / "flow.csv")
    assert [c for c in flow.columns if c in ("t", "time")] == ["t"]
    assert result.metrics["open_time_s"] > 0 and metric_unit("open_time_s") == "s"
    # the first row is the first flow output after the opening: within one output step of t = 0
    assert 0.0 <= flow["t"].iloc[0] <= 10 * result.metrics["time_step"] * 100
    assert flow["t"].iloc[-1] == pytest.approx(scene.numerics.duration, rel=0.05)


def test_particle_series_opens_in_paraview_with_physical_times(silo_run):
    """grains.pvd (read by VTK's PVD reader, as ParaView does) lists every .vtp at timestep × dt."""
    import pyvista

    scene, result = silo_run
    vtk = result.run_dir / "work" / "vtk"
    files = sorted(vtk.glob("grains_*.vtp"))
    reader = pyvista.get_reader(vtk / "grains.pvd")
    dt = result.metrics["time_step"]
    expected = [int(f.stem.split("_")[1]) * dt for f in files]
    assert len(files) == result.metrics["snapshots"] and reader.time_values == pytest.approx(expected, rel=1e-12)
    # the snapshots span the discharge: from before the opening to its end
    assert expected[0] <= result.metrics["open_time_s"] + scene.numerics.output_interval
    reader.set_active_time_value(reader.time_values[-1])
    assert reader.read()[0].n_points > 1000


def test_fem_fields_have_their_scales_beside_them(tmp_path):
    scene = load_scene(SCENES / "couette_fenicsx.toml", ["outputs=['profile', 'fields']", "numerics.cells=8"])
    result = execute(scene, tmp_path)
    scales = json.loads((result.run_dir / "work" / "fields_scale.json").read_text())
    assert (result.run_dir / "work" / "fields.xdmf").is_file()
    geo = scene.geometry
    assert scales["length_m"] == geo.height and scales["velocity_m_per_s"] == geo.plate_velocity
    assert scales["stress_pa"] == geo.pressure


def _real_runs(results, tmp_path_factory, request) -> dict[str, dict]:
    """metrics.json of real runs of every engine, across their geometries, by run folder (the
    LIGGGHTS and native DEM runs only where LIGGGHTS is installed: their fixtures need it)."""
    root = tmp_path_factory.mktemp("units")
    runs = [results.fem[0], results.analytic_twin]
    runs.append(execute(load_scene(SCENES / "poiseuille_fenicsx.toml", ["numerics.cells=8"]), root).run_dir)
    runs.append(execute(load_scene(SCENES / "poiseuille_analytic.toml"), root).run_dir)
    if shutil.which("liggghts"):
        collisions = request.getfixturevalue("collisions")
        runs += [request.getfixturevalue("silo_run")[1].run_dir, collisions[0], collisions[-1]]
    return {r.name: json.loads((r / "metrics.json").read_text()) for r in runs}


def test_every_metric_of_a_real_run_has_a_unit(results, tmp_path_factory, request):
    runs = _real_runs(results, tmp_path_factory, request)
    assert len(runs) == (7 if shutil.which("liggghts") else 4)
    missing = {name: [k for k in m if metric_unit(k) is None] for name, m in runs.items()}
    assert all(keys == [] for keys in missing.values()), missing


def test_scene_field_units_come_from_the_scene_model():
    scene = load_scene(SCENES / "silo_small.toml")
    assert scene_field_unit(scene, "material.diameter") == "m"
    assert scene_field_unit(scene, "geometry.orifice_x") == "m"
    assert scene_field_unit(scene, "material.friction") is None  # dimensionless: no unit stated
    assert scene_field_unit(scene, "no.such.field") is None
