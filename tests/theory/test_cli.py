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


def run_error(*args: str) -> tuple[int, dict, str]:
    """(exit code, the one JSON error object on stdout, stderr) of a command that must fail."""
    result = runner.invoke(theory_app, [*args, "--json"])
    assert result.exception is None or isinstance(result.exception, SystemExit), result.exception
    error = json.loads(result.stdout)       # exactly one JSON object, failures included
    assert error["status"] == "error" and error["exit_code"] == result.exit_code
    assert error["error"] in result.stderr and "Traceback" not in result.stderr
    return result.exit_code, error, result.stderr


@pytest.mark.parametrize("args, needle", [
    (["poiseuille", "--beta", "0.8", "--lambda", "20", "--variant", "thesis"], "--beta = 0.8 is outside (0, 0.723"),
    (["couette", "--eps", "0.01", "--alpha", "0.01", "--lambda", "-3"], "--lambda = -3.0 is outside [0.001, 1e+06]"),
    (["contact", "--d", "5e-4", "--density", "2500", "--en", "1.5", "--tc", "1e-5"], "--en = 1.5 is outside (0.04321, 1]"),
    (["beverloo", "--d", "5e-4", "--lx", "1e-3"], "--ly"),
    # issue 12's cases: each was a traceback, a NaN or an inconsistent answer
    (["couette", "--eps", "1e-300", "--alpha", "0.01"], "--eps = 1e-300 is outside {0} ∪ [1e-12, 10]"),
    (["couette", "--eps", "0.01", "--alpha", "1e-300"], "--alpha = 1e-300 is outside [1e-06, 100]"),
    (["couette", "--eps", "0.01", "--alpha", "1e300", "--lambda", "10"], "--alpha = 1e+300 is outside [1e-06, 100]"),
    (["couette", "--eps", "1e6", "--alpha", "0.01", "--lambda", "10"], "--eps = 1000000.0 is outside [0, 10]"),
    (["contact", "--d", "5e-4", "--density", "2500", "--en", "0.9", "--tc", "1e-300"], "--tc = 1e-300 is outside [1e-12, 1] s"),
    (["contact", "--d", "1e300", "--density", "1e300", "--en", "0.9", "--tc", "1e-5"], "--d = 1e+300 is outside [1e-09, 1] m"),
    (["contact", "--d", "5e-4", "--density", "2500", "--en", "1e-300", "--tc", "1e-5"], "--en = 1e-300 is outside (0.04321, 1]"),
    (["beverloo", "--d", "5e-4", "--orifice", "0"], "--orifice = 0.0 is outside (0, 100] m"),
    (["beverloo", "--d", "5e-4", "--lx", "0", "--ly", "0"], "--lx = 0.0 is outside (0, 100] m"),
    (["couette", "--eps", "0.01", "--alpha", "0.01", "--mu-s", "0.5", "--mu-2", "0.4"], "--mu-2 = 0.4 is outside (--mu-s = 0.5, 5]"),
    (["poiseuille", "--beta", "1", "--lambda", "20", "--i0", "0"], "--i0 = 0.0 is outside [1e-06, 10]"),
    (["couette", "--eps", "nan", "--alpha", "0.01"], "--eps = nan is outside [0, 10]"),
    (["beverloo", "--d", "5e-4", "--fit", "/nonexistent/q.csv"], "--fit = '/nonexistent/q.csv' is outside readable CSV"),
])
def test_out_of_domain_exits_2_naming_the_option(args: list, needle: str) -> None:
    code, error, _ = run_error(*args)
    assert code == 2 and needle in error["error"]


@pytest.mark.parametrize("content, needle", [
    ("D,Q\n", "at least one data row"),
    ("D,Q,sigma\n0.003,1\n0.004,2,0\n", "readable CSV files"),           # a short row
    ("D,Q\n1e300,1e300\n2e300,1\n3e300,1\n", "--fit column D = 1e+300 is outside (0, 100] m"),
    ("D,Q\n0.003,100\n", "n_points = 1"),
])
def test_bad_fit_files_exit_2(tmp_path: Path, content: str, needle: str) -> None:
    data = tmp_path / "q.csv"
    data.write_text(content)
    code, error, _ = run_error("beverloo", "--d", "5e-4", "--fit", str(data))
    assert code == 2 and needle in error["error"]


def test_a_result_that_is_not_representable_exits_1_instead_of_printing_nan() -> None:
    """ε = 10, α = 100 are both in range, but Λ = 1e6 puts a flowing layer far thinner than a
    grain on a 1e6-grain static bed: the closed form's last point is 0/0 in double precision."""
    code, error, _ = run_error("couette", "--eps", "10", "--alpha", "100", "--lambda", "1e6")
    assert code == 1 and "NaN" in error["error"]


CORNERS = {
    "couette": [["--eps", e, "--alpha", a, *lam] for e in ("0", "1e-12", "1e-3", "10")
                for a in ("1e-6", "1", "100") for lam in ([], ["--lambda", "1e-3"], ["--lambda", "1e6"])],
    "poiseuille": [["--beta", b, "--lambda", lam, "--variant", v] for b in ("1e-6", "0.5", "1", "10")
                   for lam in ("1e-3", "1e6") for v in ("thesis", "consistent")],
    "contact": [["--d", d, "--density", rho, "--tc", tc, "--en", en, "--pair", pair]
                for d in ("1e-9", "1") for rho in ("1", "1e5") for tc in ("1e-12", "1")
                for en, pair in (("0.0433", "grain-grain"), ("1e-300", "grain-wall"), ("1", "grain-grain"))],
    "beverloo": [["--d", d, "--orifice", D, "--phi", phi, "--C", C, "--k", k, "--dim", dim]
                 for d in ("1e-9", "1") for D in ("1e-300", "100") for phi in ("1e-300", "0.99")
                 for C, k in (("10", "0"), ("1e-300", "10")) for dim in ("2", "3")],
}


@pytest.mark.parametrize("command", sorted(CORNERS))
def test_corners_of_the_allowed_ranges_give_a_result_or_a_message_never_a_traceback(command: str) -> None:
    """Every corner of the ranges: exit 0 with finite JSON (null only for ∞), or exit 1/2 with one
    JSON error object; never an exception escaping, never NaN."""
    codes = []
    for args in CORNERS[command]:
        result = runner.invoke(theory_app, [command, *args, "--json"])
        assert result.exception is None or isinstance(result.exception, SystemExit), (args, result.exception)
        out = json.loads(result.stdout)
        assert result.exit_code in (0, 1, 2), args
        if result.exit_code == 0:
            assert "status" not in out and "NaN" not in result.stdout
        else:
            assert out["status"] == "error" and out["exit_code"] == result.exit_code
        codes.append(result.exit_code)
    assert codes.count(0) >= len(codes) // 3  # the ranges are not so tight that nothing runs


def test_rheology_options_reach_the_closed_forms() -> None:
    """--mu-s/--mu-2/--i0 replace the glass beads: the consistent plug half-width is µs/β²."""
    from orchestrator.theory import MuIRheology
    from orchestrator.theory.couette import solve_couette

    out = run_json("poiseuille", "--beta", "1", "--lambda", "20", "--mu-s", "0.3", "--mu-2", "0.9", "--i0", "0.5")
    assert out["plug_half_width"] == pytest.approx(0.3, rel=1e-12) and out["mu_2"] == 0.9
    rheology = MuIRheology(0.3, 0.9, 0.5)
    out = run_json("couette", "--eps", "0.01", "--alpha", "0.01", "--lambda", "5", "--points", "3",
                   "--mu-s", "0.3", "--mu-2", "0.9", "--i0", "0.5")
    exact = solve_couette(5.0, 0.01, 0.01, rheology)
    assert out["k1"] == exact.k1 and out["u"] == pytest.approx(list(exact.velocity([0.0, 0.5, 1.0])), rel=1e-14)
    assert out["lambda_c"] != run_json("couette", "--eps", "0.01", "--alpha", "0.01")["lambda_c"]
