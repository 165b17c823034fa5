"""A tour of grainflow's Python API, the way a notebook would use it (docs/api.md walks through it).

Every step uses the semi-analytic ``analytic`` engine, so the whole tour takes seconds:

1. load a scene and change it (overrides, as ``grainflow run --set`` does);
2. run it with ``execute`` and read its metrics, with units;
3. run a small study (a plate-velocity sweep) from Python;
4. query the results catalogue into a pandas DataFrame;
5. build the HTML report of the study and of a catalogue query.

    python workflows/api_tour.py --out /tmp/tour
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from orchestrator.catalogue import runs
from orchestrator.execute import execute
from orchestrator.paths import SCENES, WORKFLOWS
from orchestrator.report import build_report, metric_unit
from orchestrator.scene import load_scene
from orchestrator.scene.derived import channel_groups
from orchestrator.study import load_study, run_study


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("results/api_tour"), help="results root of the tour")
    args = parser.parse_args(argv)
    root = args.out

    # 1. A scene is a validated, immutable pydantic model; overrides are "dotted.field=TOML value".
    scene = load_scene(SCENES / "couette_analytic.toml", ["geometry.plate_velocity=0.05"])
    groups = channel_groups(scene)  # the dimensionless groups of the thesis (§5.3.1)
    print(f"1. {scene.name}: engine {scene.engine}, U0 = {scene.geometry.plate_velocity} m/s, "
          f"Λ = {groups.lam:g}, ε = {groups.eps:.3g}, α = {groups.alpha:.3g}")

    # 2. execute() writes <root>/<name>-<hash>/ (scene, manifest, metrics, profile, figures) and
    #    returns its metrics; running the same scene again reuses the finished run (cached=True).
    result = execute(scene, root)
    print(f"2. {result.run_dir} ({result.status}, cached={result.cached})")
    for key in ("lambda", "alpha", "static_height", "lambda_c"):
        print(f"   {key} = {result.metrics[key]:.4g} [{metric_unit(key)}]")

    # 3. A study is one base scene and the fields to sweep (workflows/studies/*.toml); load_study
    #    validates every scene it implies before anything runs.
    study, scenes = load_study(WORKFLOWS / "studies" / "couette_plate_velocity.toml")
    outcome = run_study(study, scenes, root)
    print(f"3. study folder {outcome.path}: {len(outcome.rows)} runs, {len(outcome.failed)} failed")
    print(outcome.table()[["geometry.plate_velocity", "static_height", "status"]].to_string(index=False))

    # 4. Every run is in <root>/catalogue.sqlite: filter on any scene field or metric.
    frame = runs(root, where="engine = 'analytic' and geometry.plate_velocity >= 0.05")
    print(f"4. catalogue: {len(frame)} runs with U0 >= 0.05 m/s")
    print(frame[["run", "geometry.plate_velocity", "metrics.static_height"]].to_string(index=False))

    # 5. Reports: one self-contained HTML file each (figures embedded), with summary.csv/json beside.
    study_page = build_report([outcome.path], root / "report_study")
    query_page = build_report(root=root, where="geometry.plate_velocity >= 0.1", out=root / "report_query")
    print(f"5. reports: {study_page} and {query_page}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
