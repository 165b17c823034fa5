"""Discharges that stop at a requested precision, on real LIGGGHTS runs."""

from __future__ import annotations

import math

import pytest

from orchestrator.engines.liggghts.deck import STOP_FILE, build_deck
from orchestrator.errors import InputError
from orchestrator.execute import execute

from .conftest import requires_liggghts, scene

TARGET = 0.08  # loose: the small silo reaches ±8 % in ~0.15 s of discharge


def test_only_a_scene_with_a_target_reads_a_control_file():
    plain = build_deck(scene("silo_small"))
    assert "include" not in plain.text and STOP_FILE not in plain.files
    deck = build_deck(scene("silo_small", f"numerics.target_precision={TARGET}"))
    assert f"include         {STOP_FILE}" in deck.text and "label           discharged" in deck.text
    assert deck.files[STOP_FILE].startswith("#")  # idle: the deck runs to its duration by hand
    assert deck.plan.target_precision == TARGET


@pytest.mark.parametrize("overrides, message", [
    (['outputs=["orifice_packing"]'], "add 'flow_rate' to outputs"),
    (['effects=["gravity", "friction", "wall_friction", "rotation"]'], "add 'recycling' to effects"),
])
def test_a_target_without_a_steady_flow_rate_is_refused(overrides, message):
    with pytest.raises(InputError, match=rf"numerics.target_precision = 0.05: .*{message}"):
        scene("silo_small", "numerics.target_precision=0.05", *overrides)


@requires_liggghts
def test_a_loose_target_stops_early_meets_it_and_agrees_with_the_fixed_run(tmp_path, silo_small_run):
    duration = 1.0
    m = execute(scene("silo_small", f"numerics.target_precision={TARGET}", f"numerics.duration={duration}"),
                tmp_path).metrics
    assert m["stopped_early"] and "known to" in m["stop_reason"]
    assert m["discharge_simulated_s"] < 0.5 * duration and m["discharge_time_saved_s"] > 0.5 * duration
    assert m["precision_target_met"] and m["flow_rate_relative_ci95"] <= TARGET
    assert m["stop_decision_relative_ci95"] <= TARGET and m["flow_rate_ci_decorrelated"]
    assert m["wall_seconds_saved_estimate"] > 0 and math.isfinite(m["discharge_wall_seconds"])
    fixed = silo_small_run[0].metrics  # the same silo run for its fixed 0.2 s
    assert abs(m["flow_rate_grains_per_s"] - fixed["flow_rate_grains_per_s"]) <= (
        m["flow_rate_ci95"] + fixed["flow_rate_ci95"])


def _write_flow(path, rows):
    with path.open("a") as f:
        for r in rows:
            f.write(" ".join(f"{v:.10g}" for v in r) + "\n")


@pytest.mark.parametrize("target, stops", [(0.05, True), (1e-3, False)])
def test_the_watch_writes_the_stop_line_once_the_growing_record_meets_the_target(tmp_path, target, stops):
    """A flow record written in pieces while the watch follows it, as LIGGGHTS does: a steady
    20 000 grains/s Poisson count, 1 ms samples: ±5 % needs 1.96² / (20 000 × 0.05²) ≈ 0.08 s
    of steady record, ±0.1 % hundreds of seconds. The decision is the same however the writes
    and the looks interleave."""
    import threading
    import time

    import numpy as np

    from orchestrator.engines.liggghts import early_stop
    from orchestrator.engines.liggghts.deck import STOP_FILE_STOP

    rng = np.random.default_rng(1)
    t = 1e-3 * np.arange(1, 1001)
    count = np.cumsum(rng.poisson(20.0, t.size))
    rows = np.column_stack([0.3 + t, count, count * 1e-7, np.full(t.size, 1500), np.full(t.size, 1400)])
    flow, stop = tmp_path / "flow.txt", tmp_path / STOP_FILE
    flow.write_text("# time count mass atoms inside\n")
    watch = early_stop.PrecisionWatch(flow, stop, target, planned=1.0)
    done = threading.Event()
    follower = threading.Thread(target=watch.follow, args=(done,))
    old_interval, early_stop.POLL_INTERVAL = early_stop.POLL_INTERVAL, 0.01
    try:
        follower.start()
        for piece in np.array_split(rows, 50):
            _write_flow(flow, piece)
            time.sleep(0.02)
        time.sleep(0.05)
    finally:
        done.set()
        follower.join()
        early_stop.POLL_INTERVAL = old_interval
    outcome = watch.outcome(simulated=float(t[-1] - t[0])).metrics()
    assert outcome["stopped_early"] is stops and (stop.exists() and stop.read_text() == STOP_FILE_STOP) is stops
    if stops:
        assert outcome["stop_decision_relative_ci95"] <= target and outcome["stop_decision_time_s"] < 0.6
        # the same record read at once, checked stride by stride, gives the same decision
        from orchestrator.analysis.precision import stop_discharge

        first = next(n for n in range(early_stop.MIN_ROWS, t.size + 1, early_stop.CHECK_STRIDE)
                     if stop_discharge(t[:n] - t[0], count[:n], target) is not None)
        assert watch.decided_rows == first and watch.decided_at == pytest.approx(t[first - 1] - t[0])
    else:
        assert "ran out before Q was known" in outcome["stop_reason"] and outcome["stop_decision_time_s"] is None
