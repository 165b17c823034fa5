"""Property-based fuzzing of the scene model (hypothesis): mutations of the reference scenes.

Each generated scene (wrong types, out-of-range and extreme numbers, missing and unknown keys, bad
effect/output combinations, other engines and geometries) must either be refused with an
InputError whose every line starts with the field path, or validate; a validated scene passes its
engine's ``check()`` or is refused there with an InputError (and ``execute`` then writes nothing),
and a validated LIGGGHTS scene builds a deck that LIGGGHTS can parse: finite numbers and 32-bit
integers. No solver is started. The figures are printed (``-s``) and bounded below.
"""

from __future__ import annotations

import copy
import math
import os
import re
import tempfile
from collections import Counter
from pathlib import Path
from typing import Any, Literal, get_args, get_origin

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from orchestrator.engines import get_engine
from orchestrator.engines.liggghts.engine import LiggghtsEngine
from orchestrator.errors import InputError, MissingDependencyError
from orchestrator.execute import execute
from orchestrator.scene import scene_from_dict
from orchestrator.scene.effects import Effect, Output
from orchestrator.scene.loading import read_toml
from orchestrator.scene import model

SCENES = Path(__file__).resolve().parents[2] / "workflows" / "scenes"
REFERENCE = {path.stem: read_toml(path) for path in sorted(SCENES.glob("*.toml"))}
SECTIONS: dict[str, tuple[type, ...]] = {
    "": (model.Scene,),
    "material": (model.Material,),
    "rheology": (model.Rheology,),
    "numerics": (model.Numerics,),
    "numerics.regularisation": (model.Regularisation,),
    "geometry": (model.SiloGeometry, model.CollisionGeometry, model.ChannelGeometry),
}
NESTED = {"material", "rheology", "numerics", "regularisation", "geometry"}
#: every leaf field the model knows, as a dotted path
FIELD_PATHS = sorted(
    {f"{prefix + '.' if prefix else ''}{name}" for prefix, models in SECTIONS.items()
     for cls in models for name in cls.model_fields if name not in NESTED}
)
TOP_LEVEL = set(model.Scene.model_fields)


def _literals(annotation: Any) -> set[str]:
    found: set[str] = set()
    if get_origin(annotation) is Literal:
        found |= {a for a in get_args(annotation) if isinstance(a, str)}
    for arg in get_args(annotation):
        found |= _literals(arg)
    return found


#: every string choice the model offers (engines, kinds, flows, regularisations, ...)
LITERALS = sorted({lit for models in SECTIONS.values() for cls in models
                   for info in cls.model_fields.values() for lit in _literals(info.annotation)})
EXTREMES = [0, 0.0, -1, -1.0, 1e-300, 1e300, -1e300, math.nan, math.inf, -math.inf, 1e-12, 1e12,
            2**31, 2**63 - 1, -(2**63),
            # values at or near the field bounds, where a valid scene is most extreme
            1e-9, 1e-6, 1e-4, 1e-3, 0.01, 1.0, 10.0, 100.0, 1e3, 1e4, 1e5, 1e7, 1e9]
#: LIGGGHTS reads integers as 32-bit ints
MAX_LIGGGHTS_INT = 2**31 - 1


def _get(raw: dict, path: str) -> Any:
    node: Any = raw
    for part in path.split("."):
        if not isinstance(node, dict) or part not in node:
            return None
        node = node[part]
    return node


def _set(raw: dict, path: str, value: Any) -> None:
    *parents, leaf = path.split(".")
    node = raw
    for part in parents:
        if not isinstance(node.get(part), dict):
            node[part] = {}
        node = node[part]
    node[leaf] = value


def _delete(raw: dict, path: str) -> None:
    *parents, leaf = path.split(".")
    node = _get(raw, ".".join(parents)) if parents else raw
    if isinstance(node, dict):
        node.pop(leaf, None)


@st.composite
def _value(draw, current: Any) -> Any:
    """A replacement for ``current``: plausible, scaled, extreme or of the wrong type."""
    options = [
        st.sampled_from(EXTREMES),
        st.floats(allow_nan=True, allow_infinity=True),
        st.integers(-(10**6), 10**10),
        st.sampled_from(LITERALS),
        st.text(max_size=8),
        st.booleans(),
        st.just([]),
        st.just({"x": 1}),
    ]
    if isinstance(current, (int, float)) and not isinstance(current, bool):
        scale = st.integers(-15, 15).map(lambda k: current * 10.0**k)
        # plausible changes, drawn most often, so that many mutants validate and reach the deck
        nudge = st.floats(0.3, 3.0).map(lambda f: type(current)(current * f))
        options += [scale, scale, nudge, nudge, nudge, nudge, nudge, nudge, nudge, nudge,
                    st.just(str(current)), st.just([current])]
        if isinstance(current, int):
            options.append(st.just(float(current)))
    if isinstance(current, list):
        options.append(st.just(current[::-1]))
    return draw(st.one_of(options))


@st.composite
def _mutation(draw, raw: dict) -> None:
    kinds = ["plausible"] * 8 + ["set"] * 4 + ["delete", "unknown", "effects", "outputs"]
    kind = draw(st.sampled_from(kinds))
    present = [p for p in FIELD_PATHS if _get(raw, p) is not None]
    numeric = [p for p in present if type(_get(raw, p)) in (int, float)]
    if kind == "plausible" and numeric:  # within a factor 3 of the reference: often still valid
        path = draw(st.sampled_from(numeric))
        current = _get(raw, path)
        _set(raw, path, type(current)(current * draw(st.floats(0.3, 3.0))))
    elif kind in ("set", "plausible"):
        path = draw(st.sampled_from(present) | st.sampled_from(FIELD_PATHS))
        _set(raw, path, draw(_value(_get(raw, path))))
    elif kind == "delete":
        _delete(raw, draw(st.sampled_from(present + ["material", "geometry"])))
    elif kind == "unknown":
        section = draw(st.sampled_from(["", "material", "geometry", "numerics", "rheology"]))
        key = draw(st.sampled_from(["spin", "orifice_z", "dt"]))
        _set(raw, f"{section}.{key}" if section else key, 1.0)
    else:  # another combination of effects or outputs: valid names mostly, sometimes unknown or repeated
        names = [e.value for e in Effect] if kind == "effects" else [o.value for o in Output]
        extra = ["magnetism"] if kind == "effects" else ["everything"]
        valid = st.lists(st.sampled_from(names), unique=True, max_size=6)
        raw[kind] = draw(valid | valid | valid | st.lists(st.sampled_from(names + extra), max_size=6))


@st.composite
def mutated_scenes(draw) -> dict:
    """A reference scene with one to four mutations."""
    raw = copy.deepcopy(REFERENCE[draw(st.sampled_from(sorted(REFERENCE)))])
    for _ in range(draw(st.sampled_from([1, 1, 1, 2, 2, 3, 4]))):
        draw(_mutation(raw))
    return raw


def _names_fields(message: str) -> bool:
    """Every line after the header starts with a scene field path ("geometry.height = ..."), or
    with the path of an unknown key ("geometry.spin: unknown key")."""
    lines = [line.strip() for line in message.splitlines()[1:]]
    path = re.compile(r"^(\w+)(\.\w+)*(: unknown key)?")
    return bool(lines) and all(
        (match := path.match(line)) is not None and (match.group(1) in TOP_LEVEL or match.group(3))
        for line in lines
    )


def _deck_problems(folder: Path) -> list[str]:
    """Numbers in the deck LIGGGHTS would reject: nan/inf, integers beyond 32 bits."""
    problems = []
    for path in [folder / "in.liggghts", folder / "seeds.txt"]:
        if not path.exists():
            continue
        text = "\n".join(line.partition("#")[0] for line in path.read_text().splitlines())  # no comments
        if re.search(r"\b(nan|inf)\b", text):  # Python's spelling; LIGGGHTS's own INF is fine
            problems.append(f"{path.name}: nan/inf")
        big = [int(t) for t in re.findall(r"(?<![\w.+-])\d+(?![\w.])", text) if int(t) > MAX_LIGGGHTS_INT]
        if big:
            problems.append(f"{path.name}: integers beyond 32 bits {big[:3]}")
    return problems


def test_fuzzed_scenes_are_refused_cleanly_or_build(tmp_path):
    figures: Counter[str] = Counter()
    failures: list[str] = []

    # deterministic by default (same cases every run); FUZZ_RANDOM=1 FUZZ_EXAMPLES=4000 explores
    @settings(max_examples=int(os.environ.get("FUZZ_EXAMPLES", 1000)), deadline=None,
              derandomize=not os.environ.get("FUZZ_RANDOM"), database=None,
              suppress_health_check=list(HealthCheck))
    @given(raw=mutated_scenes())
    def one(raw: dict) -> None:
        figures["tried"] += 1
        try:
            scene = scene_from_dict(raw)
        except InputError as exc:
            figures["refused by the model"] += 1
            if not _names_fields(str(exc)):
                failures.append(f"message without field path: {exc}")
            return
        except Exception as exc:  # a traceback a user would see
            figures["tracebacks"] += 1
            failures.append(f"traceback in validation: {type(exc).__name__}: {exc} for {raw}")
            return
        figures["validated"] += 1
        try:
            engine = get_engine(scene.engine)
            engine.check(scene)
        except InputError as exc:
            figures["refused by the engine's check"] += 1
            root = tmp_path / f"results-{figures['tried']}"
            try:
                execute(scene, root)  # the same refusal, through the one path every run takes
            except InputError:
                pass
            if root.exists() and any(root.iterdir()):
                failures.append(f"execute wrote {list(root.rglob('*'))} for a refused scene ({exc})")
            return
        except MissingDependencyError:  # a machine without this solver: nothing to check against
            figures["engine not installed"] += 1
            return
        except Exception as exc:
            figures["tracebacks"] += 1
            failures.append(f"traceback in {scene.engine}.check: {type(exc).__name__}: {exc} for {raw}")
            return
        figures["passed the engine's check"] += 1
        if scene.engine != "liggghts":
            return
        with tempfile.TemporaryDirectory() as folder:
            try:
                LiggghtsEngine().write_inputs(scene, Path(folder))
            except Exception as exc:
                figures["decks that failed"] += 1
                failures.append(f"deck failed: {type(exc).__name__}: {exc} for {raw}")
                return
            problems = _deck_problems(Path(folder))
        if problems:
            figures["decks that failed"] += 1
            failures.append(f"deck LIGGGHTS would reject: {problems} for {raw}")
        else:
            figures["decks built"] += 1

    one()
    print("\nscene fuzz figures:", dict(figures))
    assert figures["tried"] >= 500, figures
    # the mutations are not all refused: the fuzz reaches the engines and the decks
    assert figures["decks built"] >= 20 and figures["refused by the model"] >= 250, figures
    assert not failures, f"{len(failures)} failures; first ones:\n" + "\n".join(failures[:5])
