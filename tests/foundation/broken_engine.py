"""An engine that writes part of its results and then crashes (for the failure-path test)."""

import pandas as pd


class BrokenEngine:
    name = "analytic"

    def check(self, scene):
        pass

    def run(self, scene, run, options):
        run.write_table("partial", pd.DataFrame({"t": [0.0]}))
        raise RuntimeError("half-way")
