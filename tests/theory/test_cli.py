"""``grainflow theory`` subcommands through typer's CliRunner on ``theory_app``."""

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from orchestrator.cli.theory import theory_app
from orchestrator.theory.silo import beverloo_flow_rate

# "no NaN, no warning spam": any warning (numpy RuntimeWarning included) fails a test
pytestmark = pytest.mark.filterwarnings("error")

try:  # Click < 8.2 (Debian 13's python3-typer 0.15 / click 8.1) mixes stderr into stdout by default
    runner = CliRunner(mix_stderr=False)
except TypeError:  # Click >= 8.2 and typer's vendored click (PyPI typer): stderr always separate
    runner = CliRunner()


def run_json(*args: str) -> dict:
    result = runner.invoke(theory_app, [*args, "--json"])
    assert result.exit_code == 0, result.stderr
    return json.loads(result.stdout)      # exactly one JSON object, nothing else on stdout


def test_couette_lambda_c_only() -> None:
    out = run_json("couette", "--eps", "0.01", "--alpha", "0.01")
    assert out["lambda_c"] == pytest.approx(2.19616, rel=1e-5)
    assert "u" not in out


def test_couette_profile() -> None:
    out = run_json("couette", "--eps", "0.01", "--alpha", "0.01", "--lambda", "5", "--points", "11")
    assert len(out["y"]) == len(out["u"]) == 11
    assert out["u"][0] == 0.0 and out["u"][-1] == pytest.approx(1.0)
    assert out["static_height"] == pytest.approx(1 - out["lambda_c"] / 5)


def test_couette_without_gravity_has_no_critical_height() -> None:
    assert run_json("couette", "--eps", "0", "--alpha", "0.01")["lambda_c"] is None


@pytest.mark.parametrize("variant", ["thesis", "consistent"])
def test_poiseuille(variant: str) -> None:
    out = run_json("poiseuille", "--beta", "0.5" if variant == "thesis" else "1.0", "--lambda", "20",
                   "--variant", variant)
    assert out["flows"] is True
    assert out["u_max"] == pytest.approx(max(out["u"]))
    assert (out["plug_half_width"] == 0.0) == (variant == "thesis")


def test_contact() -> None:
    out = run_json("contact", "--d", "5e-4", "--density", "2500", "--en", "0.885", "--tc", "1e-5")
    assert {"kn", "gamma_n", "kt_max", "dt_recommended"} <= set(out)
    assert out["dt_recommended"] == pytest.approx(2e-7)


def test_beverloo_evaluate_and_fit(tmp_path: Path) -> None:
    d = 5e-4
    out = run_json("beverloo", "--d", str(d), "--orifice", "3e-3", "--lx", "2e-3", "--ly", "6e-3")
    assert out["D"] == pytest.approx([3e-3, 3e-3])
    assert out["Q"][0] == pytest.approx(out["Q"][1])
    D = np.linspace(4, 18, 8) * d
    Q = beverloo_flow_rate(D, d, 0.6, 1.5, 0.6)
    csv_file = tmp_path / "q.csv"
    # float(): numpy >= 2 (Debian 13) reprs a numpy scalar as 'np.float64(...)', not a number
    csv_file.write_text("D,Q\n" + "".join(f"{float(a)!r},{float(b)!r}\n" for a, b in zip(D, Q)))
    out = run_json("beverloo", "--d", str(d), "--fit", str(csv_file), "--orifice", "5e-3")
    assert out["fit"]["params"]["k"] == pytest.approx(1.5, rel=1e-6)
    assert out["C"] == pytest.approx(0.6, rel=1e-6)


def test_human_output() -> None:
    result = runner.invoke(theory_app, ["couette", "--eps", "0.01", "--alpha", "0.01"])
    assert result.exit_code == 0 and "lambda_c" in result.stdout and "2.19616" in result.stdout


@pytest.mark.parametrize("args, needle", [
    (["poiseuille", "--beta", "0.8", "--lambda", "20", "--variant", "thesis"], "beta = 0.8"),
    (["couette", "--eps", "0.01", "--alpha", "0.01", "--lambda", "-3"], "lambda = -3"),
    (["contact", "--d", "5e-4", "--density", "2500", "--en", "1.5", "--tc", "1e-5"], "e_n = 1.5"),
    (["beverloo", "--d", "5e-4", "--lx", "1e-3"], "--ly"),
])
def test_out_of_domain_exits_2(args: list, needle: str) -> None:
    result = runner.invoke(theory_app, [*args, "--json"])
    assert result.exit_code == 2
    assert needle in result.stderr and result.stdout == ""
