"""``mpirun -np 2`` gives the serial answer to solver tolerance."""

from __future__ import annotations

import shutil

import numpy as np
import pandas as pd
import pytest

from .conftest import couette_scene, poiseuille_scene

pytestmark = [pytest.mark.mpi,
              pytest.mark.skipif(shutil.which("mpirun") is None, reason="mpirun not installed")]


@pytest.mark.parametrize("make", [lambda: couette_scene(7.5, 0.05, 0.07),
                                  lambda: poiseuille_scene(1.0)], ids=["couette", "poiseuille"])
def test_two_processes_agree_with_one(run_scene, make) -> None:
    serial = run_scene(make())
    u_serial = pd.read_csv(serial.run_dir / "profile.csv")["u"].to_numpy()
    parallel = run_scene(make(), np=2)
    assert parallel.metrics["mpi_processes"] == 2
    u_parallel = pd.read_csv(parallel.run_dir / "profile.csv")["u"].to_numpy()
    assert np.max(np.abs(u_parallel - u_serial)) < 1e-8
    assert parallel.metrics["newton_iterations"] == serial.metrics["newton_iterations"]
