"""Run directories are named by a content hash; every file is written atomically."""

from __future__ import annotations

import json
import os
import tomllib

import pandas as pd
import pytest

from orchestrator.io.atomic import atomic_write, atomic_write_json, atomic_write_text
from orchestrator.io.rundir import RunDirectory
from orchestrator.scene import run_directory_name, scene_from_dict, scene_hash, scene_to_toml


def test_same_scene_same_directory(silo):
    a, b = scene_from_dict(silo), scene_from_dict(dict(reversed(list(silo.items()))))
    assert scene_hash(a) == scene_hash(b)
    assert run_directory_name(a) == run_directory_name(b) == f"silo_test-{scene_hash(a)}"


def test_defaults_written_or_not_hash_the_same(silo):
    explicit = {**silo, "numerics": {"time_step_fraction": 0.02}}
    assert scene_hash(scene_from_dict(explicit)) == scene_hash(scene_from_dict(silo))


@pytest.mark.parametrize(
    ("section", "key", "value"),
    [
        ("material", "friction", 0.49),
        ("material", "restitution", 0.9),
        ("geometry", "orifice_x", 0.006),
        ("numerics", "time_step_fraction", 0.01),
        (None, "seed", 7),
        (None, "effects", ["gravity", "recycling", "friction"]),
    ],
)
def test_any_change_gives_a_new_directory(silo, section, key, value):
    changed = {**silo}
    if section is None:
        changed[key] = value
    else:
        changed[section] = {**silo.get(section, {}), key: value}
    assert scene_hash(scene_from_dict(changed)) != scene_hash(scene_from_dict(silo))


def test_normalised_toml_round_trips(silo):
    scene = scene_from_dict(silo)
    again = scene_from_dict(tomllib.loads(scene_to_toml(scene)))
    assert again == scene and scene_to_toml(again) == scene_to_toml(scene)


def test_atomic_write_replaces_whole_file(tmp_path):
    target = tmp_path / "metrics.json"
    atomic_write_json(target, {"q": 1.0})
    atomic_write_json(target, {"q": 2.0})
    assert json.loads(target.read_text()) == {"q": 2.0}
    assert [p.name for p in tmp_path.iterdir()] == ["metrics.json"]


def test_interrupted_write_leaves_old_file_and_no_temp(tmp_path):
    target = tmp_path / "table.csv"
    atomic_write_text(target, "old complete content\n")

    def half_then_crash(handle):
        handle.write(b"new partial")
        raise KeyboardInterrupt  # as if the user pressed Ctrl-C mid-write

    with pytest.raises(KeyboardInterrupt):
        atomic_write(target, half_then_crash)
    assert target.read_text() == "old complete content\n"
    assert sorted(os.listdir(tmp_path)) == ["table.csv"]


def test_nan_is_refused_not_written(tmp_path):
    with pytest.raises(ValueError):
        atomic_write_json(tmp_path / "m.json", {"q": float("nan")})
    assert not (tmp_path / "m.json").exists()


def test_run_directory_layout(tmp_path, silo):
    scene = scene_from_dict(silo)
    run = RunDirectory(tmp_path, scene)
    run.write_scene()
    run.write_table("flow", pd.DataFrame({"t": [0.0, 0.1], "n": [0, 12]}))
    assert run.path.name == run_directory_name(scene)
    assert scene_from_dict(tomllib.loads((run.path / "scene.toml").read_text())) == scene
    assert pd.read_csv(run.tables / "flow.csv")["n"].tolist() == [0, 12]
    assert not run.is_complete()


def test_atomic_files_get_ordinary_permissions(tmp_path):
    """mkstemp creates 0600 files; results must be readable like any file the user writes."""
    target = atomic_write_text(tmp_path / "scene.toml", "x = 1\n")
    probe = tmp_path / "probe"
    probe.write_text("")
    assert target.stat().st_mode & 0o777 == probe.stat().st_mode & 0o777
