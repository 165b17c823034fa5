"""Timings of the results catalogue (issue 13 targets: a query over 10 000 catalogued runs < 0.5 s,
reindexing 1 000 run folders < 10 s).

Run: ``.venv/bin/python bench/bench_catalogue.py [--runs 10000]``. Writes synthetic run folders
(the real scene files of workflows/scenes with swept fields, a manifest and metrics like an
engine's) to a temporary folder, then times reindexing, queries through the Python API and through
the command line (which includes starting Python). Prints best-of-N times; no assertions, since
the machine may be shared and timings are for reading, not for gating.
"""

from __future__ import annotations

import argparse
import json
import os
import random
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import tomli_w

from orchestrator.catalogue import find, record, reindex
from orchestrator.catalogue.index import catalogue_path
from orchestrator.scene import load_scene, scene_to_dict

REPO = Path(__file__).resolve().parents[1]
SCENES = {engine: REPO / "workflows" / "scenes" / f for engine, f in
          (("liggghts", "silo_small.toml"), ("fenicsx", "couette_fenicsx.toml"), ("analytic", "couette_analytic.toml"))}
QUERIES = (
    "engine = 'liggghts' and material.friction > 0.3",
    "geometry.orifice_x > 0.004 and geometry.orifice_x <= 0.006",
    "status != 'ok' or metrics.flow_rate is null",
    "name like 'sweep_1%' and (material.restitution < 0.8 or not material.friction in (0.2, 0.4))",
)


def write_folders(root: Path, count: int, seed: int = 1) -> None:
    """``count`` run folders under ``root``: scene.toml, manifest.json, metrics.json each."""
    rng = random.Random(seed)
    bases = {engine: scene_to_dict(load_scene(path)) for engine, path in SCENES.items()}
    for i in range(count):
        engine = rng.choice(list(bases))
        scene = json.loads(json.dumps(bases[engine]))
        scene["name"] = f"sweep_{i % 50}"
        scene["material"]["friction"] = round(rng.uniform(0.1, 0.9), 3)
        scene["material"]["restitution"] = round(rng.uniform(0.5, 0.95), 3)
        if engine == "liggghts":
            scene["geometry"]["orifice_x"] = round(rng.uniform(0.002, 0.008), 5)
            metrics = {"flow_rate": rng.uniform(1e-3, 1e-2), "flow_rate_error": rng.uniform(1e-5, 1e-4),
                       "orifice_packing": rng.uniform(0.5, 0.6), "janssen_lambda": rng.uniform(0.01, 0.05)}
        else:
            metrics = {"lambda": 10.0, "lambda_c": rng.uniform(5, 15), "alpha": rng.uniform(0.05, 0.3),
                       "l2_error": rng.uniform(1e-5, 1e-2) if engine == "fenicsx" else None}
        digest = f"{i:012x}"
        folder = root / f"{scene['name']}-{digest}"
        folder.mkdir(parents=True)
        (folder / "scene.toml").write_text(tomli_w.dumps(scene))
        status = rng.choices(["ok", "failed", "running"], weights=[95, 4, 1])[0]
        manifest = {"scene_hash": digest, "scene_name": scene["name"], "engine": engine, "host": "bench-host",
                    "pid": 1, "np": 1, "platform": "bench", "status": status,
                    "start_time": "2026-01-01T00:00:00+00:00", "end_time": "2026-01-01T00:01:00+00:00",
                    "wall_seconds": rng.uniform(1, 100), "cpu_seconds": rng.uniform(1, 100),
                    "versions": {"grainflow": "0.1.0", "python": "3.11.2", "liggghts": "3.8.0"}}
        (folder / "manifest.json").write_text(json.dumps(manifest))
        if status == "ok":
            (folder / "metrics.json").write_text(json.dumps(metrics))


def best(action, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        action()
        times.append(time.perf_counter() - start)
    return min(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=10_000, help="run folders in the big catalogue")
    parser.add_argument("--reindex-runs", type=int, default=1_000, help="run folders of the reindex timing")
    args = parser.parse_args()
    queries = QUERIES
    with tempfile.TemporaryDirectory(prefix="bench_catalogue_") as tmp:
        small, big = Path(tmp, "small"), Path(tmp, "big")
        write_folders(small, args.reindex_runs)
        write_folders(big, args.runs, seed=2)
        rows = [(f"reindex {args.reindex_runs} folders, new catalogue", best(
            lambda: (catalogue_path(small).unlink(missing_ok=True), reindex(small)), 3), 10.0)]
        rows.append((f"reindex {args.reindex_runs} folders, none changed", best(lambda: reindex(small), 3), None))
        start = time.perf_counter()
        reindex(big)
        rows.append((f"reindex {args.runs} folders, new catalogue (once)", time.perf_counter() - start, None))
        some = sorted(p for p in big.iterdir() if p.is_dir())[: 20]
        rows.append(("record one run into it (as execute does, twice per run)",
                     best(lambda: [record(p) for p in some], 3) / len(some), None))
        for where in queries:
            count = len(find(big, where).rows)
            rows.append((f"API   {where} ({count} runs, every field)", best(lambda: find(big, where), 5), 0.5))
        env = {**os.environ, "PYTHONPATH": str(REPO), "CI": "1"}
        for where in queries[:2]:
            for output in ("--json", "(table)"):
                command = [sys.executable, "-m", "orchestrator.cli.main", "runs", "query", str(big), "--where", where,
                           *([output] if output.startswith("--") else [])]
                rows.append((f"CLI   runs query --where \"{where}\" {output} (incl. Python start)",
                             best(lambda: subprocess.run(command, env=env, check=True, capture_output=True), 3), 0.5))
        command = [sys.executable, "-c", "import orchestrator.cli"]
        rows.append(("CLI   start-up alone: python -c 'import orchestrator.cli'",
                     best(lambda: subprocess.run(command, env=env, check=True), 3), None))
    width = max(len(name) for name, _, _ in rows)
    for name, seconds, target in rows:
        goal = f"(target {target:g} s)" if target else ""
        print(f"{name:<{width}}  {seconds:8.3f} s   {goal}")


if __name__ == "__main__":
    main()
