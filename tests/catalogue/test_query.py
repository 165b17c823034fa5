"""The --where language: compiled to parametrised SQL, run against a catalogue of real runs."""

from __future__ import annotations

import pytest

from orchestrator.catalogue import find, runs
from orchestrator.catalogue.query import compile_where
from orchestrator.errors import InputError

FIELDS = {"engine": '"engine"', "material.friction": '"material.friction"', "status": "STATUS"}


def test_values_become_parameters_and_names_the_callers_expressions():
    condition = compile_where("engine = 'lig''gghts' and not (material.friction > -3e-1 or status is null)", FIELDS)
    assert condition.sql == '(("engine" = ?) AND (NOT (("material.friction" > ?) OR (STATUS IS NULL))))'
    assert condition.params == ["lig'gghts", -0.3]
    assert condition.fields == ["engine", "material.friction", "status"]


def test_booleans_are_the_integers_sqlite_stores_them_as():
    condition = compile_where("engine != TRUE or engine IN (false, 2.5e3, 'x')", FIELDS)
    assert condition.sql == '(("engine" != ?) OR ("engine" IN (?, ?, ?)))' and condition.params == [1, 0, 2500.0, "x"]


def test_text_that_looks_like_sql_stays_a_value():
    condition = compile_where("engine = 'x'' or 1=1; drop table runs; --'", FIELDS)
    assert condition.sql == '("engine" = ?)' and condition.params == ["x' or 1=1; drop table runs; --"]


@pytest.mark.parametrize(
    "text, message",
    [
        ("material.frction > 0.3", "unknown field 'material.frction'; close matches: material.friction"),
        ("engine = 'liggghts' and", "expected a field, a number or a 'quoted string', found the end of the filter at position 24"),
        ("engine == 'x'", "expected a field, a number or a 'quoted string', found '=' at position 9"),
        ("(engine = 'x'", "expected ')', found the end of the filter"),
        ("engine = 'x' engine", "expected 'and', 'or' or the end of the filter, found 'engine' at position 14"),
        ("engine not = 'x'", "expected 'like' or 'in' after 'not'"),
        ("engine in 'x'", "expected '(' after 'in'"),
        ("engine = 'unterminated", "unexpected character \"'\" at position 10"),
        ("material.friction > 0.3 ; 1", "unexpected character ';' at position 25"),
        ("engine is 3", "expected 'null'"),
    ],
)
def test_bad_filters_name_the_problem(text, message):
    with pytest.raises(InputError, match="^.*" + _escaped(message)):
        compile_where(text, FIELDS)


def _escaped(text: str) -> str:
    import re

    return re.escape(text)


def _selected_u0(root, where):
    frame = runs(root, where)
    return sorted(frame["geometry.plate_velocity"]) if len(frame) else []


@pytest.mark.parametrize(
    "where, plate_velocities",
    [
        ("geometry.plate_velocity > 0.06 and name = 'couette_analytic'", [0.1, 0.2]),
        ("geometry.plate_velocity >= 0.1 and geometry.plate_velocity <= 0.1", [0.1, 0.1]),  # both heights
        ("engine = 'analytic' and geometry.height != 0.01", [0.05, 0.1, 0.2]),
        ("geometry.plate_velocity in (0.05, 0.2)", [0.05, 0.2]),
        ("geometry.plate_velocity not in (0.05, 0.2)", [0.1, 0.1]),
        ("name like 'POISEUILLE%'", [0.1]),  # like ignores ASCII case
        ("name not like 'couette%' or metrics.alpha < 0.1", [0.05, 0.1]),
        ("not (alpha < 0.1 or alpha > 0.2)", [0.1, 0.1]),  # bare metric name = metrics.alpha
        ("metrics.lambda = 20", [0.1]),  # Λ = H/d = 0.01 / 5e-4
        ("error is null and status = 'ok'", [0.05, 0.1, 0.1, 0.2]),
        ("error is not null", []),
        ("effects like '%hydrostatic_pressure%'", [0.05, 0.1, 0.1, 0.2]),  # lists are JSON text
        ('"geometry.plate_velocity" < 0.06', [0.05]),
    ],
)
def test_filters_on_scene_fields_metrics_and_run_facts(sweep, where, plate_velocities):
    assert _selected_u0(sweep, where) == plate_velocities


def test_an_unknown_field_of_the_real_catalogue_lists_close_matches(sweep):
    with pytest.raises(InputError) as caught:
        find(sweep, "lamda_c > 9")
    assert "unknown field 'lamda_c'" in str(caught.value) and "lambda_c" in str(caught.value)
    with pytest.raises(InputError, match="unknown field 'geometry.orifice_x'"):
        find(sweep, "geometry.orifice_x > 0")  # a silo field, and this root holds only channels


def test_chosen_fields_come_back_in_the_order_asked(sweep):
    table = find(sweep, "geometry.height = 0.01", ["lambda", "run", "status"])
    assert table.labels == ["lambda", "run", "status"]
    ((lam, run, status),) = table.rows
    assert lam == 20.0 and run.startswith("poiseuille_like-") and status == "ok"
