"""LIGGGHTS pipeline benchmarks, every ratio measured within this one run.

1. grainflow's overhead: ``execute`` (deck + run + parsing + analysis + figures) against a bare
   ``liggghts -in`` of the very same deck, meshes and seeds, in alternating pairs (target: ≤ 2 %
   on a ≥ 60 s run);
2. dump parsing throughput [MB/s] of :func:`orchestrator.io.dump.iter_dump` against
   ``pandas.read_csv`` on the same file (header lines skipped for pandas, not timed);
3. peak memory of the dump parser (tracemalloc) against the number of snapshots;
4. the runner's latency: what ``run_liggghts`` adds to a LIGGGHTS process that does nothing.

Usage: ``.venv/bin/python bench/bench_liggghts.py [--duration 0.9] [--pairs 3] [--quick]``; prints a table and
writes ``bench/results/bench_liggghts.json``.
"""

from __future__ import annotations

import argparse
import json
import resource
import shutil
import statistics
import subprocess
import tempfile
import time
import tracemalloc
from pathlib import Path

import pandas as pd

from orchestrator.engines.liggghts.engine import LiggghtsEngine
from orchestrator.engines.launch import child_environment
from orchestrator.engines.liggghts.runner import liggghts_command, run_liggghts
from orchestrator.execute import execute
from orchestrator.io.dump import iter_dump
from orchestrator.paths import PROJECT_ROOT, SCENES
from orchestrator.scene import load_scene


def _child_cpu_seconds() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def _grainflow_run(scene, root: Path) -> dict[str, float]:
    t0, cpu0 = time.perf_counter(), _child_cpu_seconds()
    result = execute(scene, root, force=True)
    wall = time.perf_counter() - t0  # everything a user waits for, manifest probes included
    return {"wall_s": wall, "liggghts_s": result.metrics["liggghts_wall_seconds"],
            "children_cpu_s": _child_cpu_seconds() - cpu0, "run_dir": str(result.run_dir)}


def _bare_run(folder: Path) -> dict[str, float]:
    t0, cpu0 = time.perf_counter(), _child_cpu_seconds()
    subprocess.run(liggghts_command("in.liggghts", 1, "log.liggghts"), cwd=folder, env=child_environment(),
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=True)
    return {"wall_s": time.perf_counter() - t0, "children_cpu_s": _child_cpu_seconds() - cpu0}


def runner_latency(folder: Path, repeats: int = 10) -> dict[str, float]:
    """What the runner adds around LIGGGHTS itself: a deck that only prints, run ``repeats`` times
    through :func:`run_liggghts` (pipe, progress parsing, screen copy) and as a bare subprocess."""
    folder.mkdir(parents=True, exist_ok=True)
    (folder / "in.liggghts").write_text('print "grainflow: nothing to do"\n')
    runner, bare = [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        run_liggghts(folder / "in.liggghts", folder)
        runner.append(time.perf_counter() - t0)
        bare.append(_bare_run(folder)["wall_s"])
    return {"runner_s": statistics.median(runner), "bare_s": statistics.median(bare),
            "added_s": statistics.median(runner) - statistics.median(bare)}


def overhead(duration: float, root: Path, pairs: int) -> dict:
    """Wall time of grainflow's whole run vs bare LIGGGHTS on the same inputs, ``pairs`` times.

    The pairs alternate which one runs first, so that a slow drift of the machine's speed falls
    on both; the medians are compared, and the time grainflow spends outside the LIGGGHTS
    process (deck, manifest, waiting for the analysis, figures) is measured within each run.
    """
    scene = load_scene(SCENES / "silo_small.toml", [f"numerics.duration={duration}"])
    bare_dir = root / "bare"
    LiggghtsEngine().write_inputs(scene, bare_dir)  # the very deck, meshes and seeds grainflow runs
    grainflow, bare = [], []
    for i in range(pairs):
        for which in ("grainflow", "bare") if i % 2 == 0 else ("bare", "grainflow"):
            if which == "grainflow":
                grainflow.append(_grainflow_run(scene, root / "grainflow"))
            else:
                bare.append(_bare_run(bare_dir))
    g_wall = statistics.median(r["wall_s"] for r in grainflow)
    b_wall = statistics.median(r["wall_s"] for r in bare)
    outside = [(r["wall_s"] - r["liggghts_s"]) / r["wall_s"] for r in grainflow]
    return {
        "pairs": pairs,
        "grainflow_wall_s": [r["wall_s"] for r in grainflow],
        "bare_liggghts_wall_s": [r["wall_s"] for r in bare],
        "liggghts_inside_grainflow_s": [r["liggghts_s"] for r in grainflow],
        "grainflow_children_cpu_s": [r["children_cpu_s"] for r in grainflow],
        "bare_liggghts_cpu_s": [r["children_cpu_s"] for r in bare],
        "median_grainflow_s": g_wall,
        "median_bare_liggghts_s": b_wall,
        # grainflow's whole run against bare LIGGGHTS (noisy: both are ~1 min runs on a shared machine)
        "overhead_fraction": (g_wall - b_wall) / g_wall,
        # robust to the machine's noise: the share of grainflow's wall time outside the LIGGGHTS process
        "outside_fraction": statistics.median(outside),
        "outside_s": statistics.median(r["wall_s"] - r["liggghts_s"] for r in grainflow),
        # does the analysis thread slow LIGGGHTS down? the CPU time of the LIGGGHTS process itself
        "liggghts_cpu_ratio": statistics.median(r["children_cpu_s"] for r in grainflow)
        / statistics.median(r["children_cpu_s"] for r in bare),
    }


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
    parser.add_argument("--duration", type=float, default=0.9, help="discharge [s] (0.9 s ≈ 75 s of LIGGGHTS)")
    parser.add_argument("--pairs", type=int, default=3, help="grainflow/bare pairs, alternating order")
    parser.add_argument("--quick", action="store_true", help="one pair of 0.05 s of discharge (a smoke test)")
    args = parser.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        results = {"runner_latency": runner_latency(root / "latency")}
        results["overhead"] = (overhead(0.05 if args.quick else args.duration, root, 1 if args.quick else args.pairs))
        dump = next((root / "grainflow").glob("*/work/dump.grains"))
        results["parsing"] = parsing(dump)
        results["memory_peak_bytes"] = memory(dump, (10, 100, 400), root)
    out = PROJECT_ROOT / "bench" / "results" / "bench_liggghts.json"
    out.parent.mkdir(exist_ok=True)
    out.write_text(json.dumps(results, indent=2) + "\n")
    o, p, m, r = results["overhead"], results["parsing"], results["memory_peak_bytes"], results["runner_latency"]
    print(f"runner latency (a deck that only prints): run_liggghts {r['runner_s']:.3f} s, "
          f"bare {r['bare_s']:.3f} s -> {r['added_s'] * 1e3:+.0f} ms")
    print(f"overhead over {o['pairs']} alternating pairs: median grainflow {o['median_grainflow_s']:.2f} s, "
          f"median bare liggghts {o['median_bare_liggghts_s']:.2f} s -> {100 * o['overhead_fraction']:.2f} % "
          f"of wall time")
    print(f"  outside the LIGGGHTS process (deck, manifest, analysis left after the run, figures): "
          f"median {o['outside_s']:.2f} s = {100 * o['outside_fraction']:.2f} % of grainflow's wall time")
    print(f"  CPU time of LIGGGHTS (+ version probes) under grainflow / bare: {o['liggghts_cpu_ratio']:.4f}")
    print(f"parsing {p['file_mb']:.1f} MB: grainflow {p['grainflow_mb_per_s']:.1f} MB/s, "
          f"pandas.read_csv {p['pandas_mb_per_s']:.1f} MB/s (ratio {p['ratio']:.2f})")
    print("parser peak memory by snapshots: " + ", ".join(f"{n}: {b / 1e6:.2f} MB" for n, b in m.items()))
    print(f"written {out}")


if __name__ == "__main__":
    main()
