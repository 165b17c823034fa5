"""The default demo (`make demo`): real LIGGGHTS and DOLFINx runs, the semi-analytic yardstick,
and a comparison report, written under --out (default results/demo).

Each scene is a reference scene of workflows/scenes/; the demo stops with the solver's message if
one fails. It takes a few minutes on two cores.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from orchestrator.engines import RunOptions
from orchestrator.errors import GrainflowError
from orchestrator.execute import execute
from orchestrator.paths import SCENES
from orchestrator.report import KEY_METRICS, build_report
from orchestrator.scene import load_scene

#: (scene, why it is in the demo)
DEMO_SCENES = (
    ("collision_liggghts", "LIGGGHTS: one binary collision, restitution and contact time measured"),
    ("silo_small", "LIGGGHTS: a small silo discharging with recycling"),
    ("couette_fenicsx", "DOLFINx: µ(I) Couette flow with gravity"),
    ("couette_analytic", "theory: the semi-analytic Couette profile of the same groups"),
    ("poiseuille_fenicsx", "DOLFINx: µ(I) Poiseuille flow with its rigid central plug"),
    ("channel_fenicsx", "DOLFINx: the thesis's inlet channel, Taylor–Hood in time"),
)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("results/demo"), help="results root")
    parser.add_argument("--np", type=int, default=1, help="MPI ranks per solver run")
    args = parser.parse_args(argv)
    run_dirs = []
    for name, why in DEMO_SCENES:
        print(f"==> {name}: {why}", flush=True)
        start = time.perf_counter()
        try:
            result = execute(load_scene(SCENES / f"{name}.toml"), args.out, RunOptions(np=args.np))
        except GrainflowError as exc:
            print(f"demo failed on {name}:\n{exc}", file=sys.stderr)
            return exc.exit_code
        run_dirs.append(result.run_dir)
        print(f"    {result.run_dir} ({time.perf_counter() - start:.1f} s{', cached' if result.cached else ''})")
        for key in KEY_METRICS:
            value = result.metrics.get(key)
            if isinstance(value, (int, float)) and not isinstance(value, bool):
                print(f"    {key:30s} {value:.6g}")
    page = build_report(run_dirs, args.out / "report")
    print(f"==> report: {page}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
