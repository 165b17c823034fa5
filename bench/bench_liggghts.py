"""LIGGGHTS pipeline benchmarks, every ratio measured within this one run.

1. grainflow's overhead: ``execute`` (deck + run + parsing + analysis + figures) against a bare
   ``liggghts -in`` of the very same deck, meshes and seeds (target: ≤ 2 % on a ≥ 60 s run);
2. dump parsing throughput [MB/s] of :func:`orchestrator.io.dump.iter_dump` against
   ``pandas.read_csv`` on the same file (header lines skipped for pandas, not timed);
3. peak memory of the dump parser (tracemalloc) against the number of snapshots.

Usage: ``.venv/bin/python bench/bench_liggghts.py [--duration 0.6] [--quick]``; prints a table and
writes ``bench/results/bench_liggghts.json``.
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import tempfile
import time
import tracemalloc
from pathlib import Path

import pandas as pd

from orchestrator.engines.liggghts.runner import child_environment, liggghts_command
from orchestrator.execute import execute
from orchestrator.io.dump import iter_dump
from orchestrator.paths import PROJECT_ROOT, SCENES
from orchestrator.scene import load_scene


def overhead(duration: float, root: Path) -> dict[str, float]:
    """Wall time of grainflow's whole run vs bare LIGGGHTS on the same inputs."""
    scene = load_scene(SCENES / "silo_small.toml", [f"numerics.duration={duration}"])
    t0 = time.perf_counter()  # everything a user waits for, manifest probes included
    result = execute(scene, root / "grainflow", force=True)
    grainflow = time.perf_counter() - t0
    bare_dir = root / "bare"
    shutil.copytree(result.run_dir / "work", bare_dir,
                    ignore=shutil.ignore_patterns("dump.*", "flow.txt", "log.*", "vtk"))
    t0 = time.perf_counter()
    subprocess.run(liggghts_command("in.liggghts", 1, "log.liggghts"), cwd=bare_dir, env=child_environment(),
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=True)
    bare = time.perf_counter() - t0
    inside = result.metrics["liggghts_wall_seconds"]
    return {"grainflow_s": grainflow, "bare_liggghts_s": bare, "liggghts_inside_grainflow_s": inside,
            "outside_liggghts_s": grainflow - inside,
            "overhead_fraction": (grainflow - bare) / grainflow,
            # robust to the machine's noise: time grainflow spends outside the LIGGGHTS process
            "outside_fraction": (grainflow - inside) / grainflow}


def _header_lines(path: Path) -> list[int]:
    skip, lines = [], path.read_text().splitlines()
    i = 0
    while i < len(lines):
        if lines[i].startswith("ITEM: ATOMS"):
            n = int(lines[i - 5])  # the NUMBER OF ATOMS value, above BOX BOUNDS and its 3 lines
            skip.append(i)
            i += n + 1
        else:
            skip.append(i)
            i += 1
    return skip


def parsing(dump: Path) -> dict[str, float]:
    """MB/s of iter_dump and of pandas.read_csv over the same file (best of 3 each)."""
    size_mb = dump.stat().st_size / 1e6
    skip = set(_header_lines(dump))

    def ours() -> None:
        for _ in iter_dump(dump):
            pass

    def theirs() -> None:
        pd.read_csv(dump, sep=r"\s+", header=None, skiprows=lambda i: i in skip, engine="c")

    times = {}
    for name, fn in (("grainflow", ours), ("pandas", theirs)):
        best = float("inf")
        for _ in range(3):
            t0 = time.perf_counter()
            fn()
            best = min(best, time.perf_counter() - t0)
        times[name] = best
    return {"file_mb": size_mb, "grainflow_mb_per_s": size_mb / times["grainflow"],
            "pandas_mb_per_s": size_mb / times["pandas"], "ratio": times["pandas"] / times["grainflow"]}


def memory(dump: Path, counts: tuple[int, ...], folder: Path) -> dict[str, int]:
    """Peak traced memory [bytes] of a full pass over dumps of ``counts`` snapshots."""
    block = "ITEM: TIMESTEP" + dump.read_text().split("ITEM: TIMESTEP")[-1]
    peaks = {}
    for n in counts:
        path = folder / f"mem{n}.dump"
        path.write_text(block * n)
        tracemalloc.start()
        for _ in iter_dump(path):
            pass
        peaks[str(n)] = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        path.unlink()
    return peaks


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--duration", type=float, default=0.6, help="discharge [s] (0.6 s ≈ 60+ s of LIGGGHTS)")
    parser.add_argument("--quick", action="store_true", help="0.05 s of discharge (a smoke test)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        results = {"overhead": overhead(0.05 if args.quick else args.duration, root)}
        dump = next((root / "grainflow").glob("*/work/dump.grains"))
        results["parsing"] = parsing(dump)
        results["memory_peak_bytes"] = memory(dump, (10, 100, 400), root)
    out = PROJECT_ROOT / "bench" / "results" / "bench_liggghts.json"
    out.parent.mkdir(exist_ok=True)
    out.write_text(json.dumps(results, indent=2) + "\n")
    o, p, m = results["overhead"], results["parsing"], results["memory_peak_bytes"]
    print(f"overhead: grainflow {o['grainflow_s']:.2f} s, bare liggghts {o['bare_liggghts_s']:.2f} s "
          f"-> {100 * o['overhead_fraction']:.2f} % of wall time; outside the LIGGGHTS process (deck, "
          f"manifest, parsing, analysis, figures): {o['outside_liggghts_s']:.2f} s = "
          f"{100 * o['outside_fraction']:.2f} %")
    print(f"parsing {p['file_mb']:.1f} MB: grainflow {p['grainflow_mb_per_s']:.1f} MB/s, "
          f"pandas.read_csv {p['pandas_mb_per_s']:.1f} MB/s (ratio {p['ratio']:.2f})")
    print("parser peak memory by snapshots: " + ", ".join(f"{n}: {b / 1e6:.2f} MB" for n, b in m.items()))
    print(f"written {out}")


if __name__ == "__main__":
    main()
