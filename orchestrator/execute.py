"""Run one scene end to end: check → run directory → engine → metrics and manifest.

This is the single path every caller takes (CLI, studies, tests), so every run directory has the
same layout and every failure the same shape: status ``failed`` with the error in the manifest,
and whatever the engine completed left on disk. That includes being stopped: Ctrl-C, and SIGTERM
or SIGHUP (a ``kill``, a closed terminal, a batch scheduler), which raise :class:`RunTerminated`
while the engine runs. A ``kill -9`` cannot be caught; the solver processes still die with
grainflow (:mod:`orchestrator.engines.launch`), and the run reads ``interrupted``
(:func:`orchestrator.io.rundir.classify_status`: dead PID or stale heartbeat), which a rerun
says before running it again.

Two processes running the same scene into one results folder do not both write it: the run
folder is locked (:meth:`RunDirectory.locked`), the second waits for the first, then reuses its
result, or runs it again if it did not end ``ok``, and says which (stderr and ``RunResult.note``).
"""

from __future__ import annotations

import contextlib
import dataclasses
import os
import platform
import resource
import signal
import sys
import threading
import time
import traceback
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterator, Optional

from orchestrator.catalogue import try_record
from orchestrator.engines import Engine, RunOptions, get_engine
from orchestrator.environment import manifest_versions
from orchestrator.errors import GrainflowError, SolverError
from orchestrator.io.rundir import (
    STATUS_FAILED, STATUS_INTERRUPTED, STATUS_OK, STATUS_RUNNING, RunDirectory, null_non_finite, utc_now,
)
from orchestrator.scene import Scene

DEFAULT_RESULTS_ROOT = Path("results")
#: Signals that stop a run and are recorded, like Ctrl-C, as a failure with the reason.
STOP_SIGNALS = (signal.SIGTERM, signal.SIGHUP)


class RunTerminated(GrainflowError):
    """grainflow received one of :data:`STOP_SIGNALS` while a solver ran; exit code 128 + signal."""

    def __init__(self, signum: int) -> None:
        super().__init__(f"terminated by {signal.Signals(signum).name}: grainflow was asked to stop "
                         "(a kill, a closed terminal or a batch scheduler)")
        self.signum = signum
        self.exit_code = 128 + signum


@contextlib.contextmanager
def stop_signals_raise(received: Optional[list[int]] = None) -> Iterator[None]:
    """While inside, :data:`STOP_SIGNALS` raise :class:`RunTerminated` (in the main thread; Python
    delivers signals to no other, so elsewhere this does nothing), unless the caller ignores them.

    The signal numbers are also appended to ``received``: code that catches every exception (a
    template compiler, a library's retry loop) may turn the RunTerminated into another one on its
    way up, and the caller must still know that grainflow was asked to stop.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum: int, frame: Any) -> None:
        if received is not None:
            received.append(signum)
        raise RunTerminated(signum)

    # a signal the caller ignores stays ignored: under nohup a closed terminal must not stop the run
    caught = [sig for sig in STOP_SIGNALS if signal.getsignal(sig) is not signal.SIG_IGN]
    previous = {sig: signal.signal(sig, handler) for sig in caught}
    try:
        yield
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old if old is not None else signal.SIG_DFL)


@dataclass(frozen=True)
class RunResult:
    """Where a run lives, how it ended and its metrics; ``note`` says how it came about when that
    was not a plain run or reuse (waited for a concurrent run, reran an interrupted one)."""

    run_dir: Path
    status: str
    metrics: dict[str, Any]
    cached: bool = False
    note: Optional[str] = None

    def to_dict(self) -> dict[str, Any]:
        facts = {"run_dir": str(self.run_dir), "status": self.status, "cached": self.cached}
        return {**self.metrics, **facts, **({"note": self.note} if self.note else {})}


def notice(message: str) -> None:
    """Tell the person at the terminal (stderr) what grainflow decided: waiting, reusing, rerunning."""
    print(f"grainflow: {message}", file=sys.stderr, flush=True)


def _cpu_seconds() -> float:
    own = resource.getrusage(resource.RUSAGE_SELF)
    children = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + children.ru_utime + children.ru_stime


def execute(
    scene: Scene,
    results_root: str | Path = DEFAULT_RESULTS_ROOT,
    options: RunOptions = RunOptions(),
    force: bool = False,
    engine: Optional[Engine] = None,
) -> RunResult:
    """Run ``scene`` into ``results_root/<name>-<hash>``; reuse a complete earlier run unless ``force``.

    ``engine`` defaults to the one the scene names (an explicit one is for embedding and tests).

    Raises the engine's :class:`~orchestrator.errors.GrainflowError` after recording it.
    """
    engine = engine or get_engine(scene.engine)
    engine.check(scene)  # bad input never creates a run directory
    run = RunDirectory(results_root, scene)
    if run.is_complete() and not force:
        return RunResult(run.path, STATUS_OK, run.read_metrics() or {}, cached=True)
    with run.locked(on_wait=notice) as waited:
        if waited and run.is_complete():  # the run we waited for did it: its result is current
            note = f"waited for a concurrent run of {run.path.name}; reused its result"
            notice(note)
            return RunResult(run.path, STATUS_OK, run.read_metrics() or {}, cached=True, note=note)
        # we hold the lock, so a manifest still "running" was left by a process that is gone
        previous = run.status()
        previous = STATUS_INTERRUPTED if previous == STATUS_RUNNING else previous
        note = None
        if waited:
            note = f"waited for a concurrent run of {run.path.name}, which ended {previous}: running it again"
        elif previous == STATUS_INTERRUPTED:
            note = f"the earlier run of {run.path.name} was interrupted: running it again"
        if note:
            notice(note)
        if previous == STATUS_INTERRUPTED and not force:  # an engine with checkpoints continues
            options = dataclasses.replace(options, resume=True)
        return _run_locked(scene, run, engine, options, previous, note)


def _run_locked(
    scene: Scene, run: RunDirectory, engine: Engine, options: RunOptions,
    previous: Optional[str], note: Optional[str],
) -> RunResult:
    """The run itself, the run folder's lock held: manifest ``running``, engine, metrics, final manifest."""
    run.metrics_path.unlink(missing_ok=True)  # metrics of an older attempt must not look current
    run.write_scene()
    # probing the solvers' versions runs two subprocesses: overlap it with the run itself
    versions = ThreadPoolExecutor(max_workers=1).submit(manifest_versions)
    manifest: dict[str, Any] = {
        "scene_hash": run.hash,
        "scene_name": scene.name,
        "engine": scene.engine,
        "host": platform.node(),
        "pid": os.getpid(),  # with host and the heartbeat: a run left "running" reads "interrupted"
        "platform": platform.platform(),
        "np": options.np,
        "start_time": utc_now(),
        "status": STATUS_RUNNING,
    }
    if previous is not None:
        manifest["previous_status"] = previous
    run.write_manifest(manifest)
    try_record(run.path)
    wall0, cpu0 = time.perf_counter(), _cpu_seconds()

    def finish(status: str, error: Optional[str] = None) -> None:
        manifest.update(
            versions=versions.result(),
            status=status,
            end_time=utc_now(),
            wall_seconds=round(time.perf_counter() - wall0, 3),
            cpu_seconds=round(_cpu_seconds() - cpu0, 3),
        )
        if error is not None:
            manifest["error"] = error
        run.write_manifest(manifest)
        try_record(run.path)

    received: list[int] = []
    try:
        with run.heartbeat(), stop_signals_raise(received):
            metrics = engine.run(scene, run, options)
    except Exception as exc:
        if received and not isinstance(exc, RunTerminated):
            # the RunTerminated was turned into another exception on its way up (Jinja's compiler
            # does that): grainflow was still asked to stop, and a study must stop too
            exc = RunTerminated(received[0])
        if isinstance(exc, GrainflowError):  # RunTerminated included
            finish(STATUS_FAILED, str(exc))
            raise exc
        # an engine bug: record it, then let it surface
        finish(STATUS_FAILED, "".join(traceback.format_exception(exc)))
        raise SolverError(f"engine '{scene.engine}' crashed: {type(exc).__name__}: {exc}") from exc
    except KeyboardInterrupt:
        finish(STATUS_FAILED, "interrupted by the user")
        raise
    if "resumed_from" in metrics:  # the engine continued the interrupted attempt from a checkpoint
        manifest["resumed_from"] = metrics["resumed_from"]
    metrics, non_finite = null_non_finite(metrics)
    if non_finite:
        metrics["non_finite_metrics"] = non_finite
        notice(f"{run.path.name}: metric(s) {', '.join(non_finite)} not finite (NaN or infinite): "
               "written as null")
    try:
        run.write_metrics(metrics)
    except Exception as exc:  # e.g. a type JSON cannot hold: the manifest must still end
        finish(STATUS_FAILED, f"metrics could not be written: {type(exc).__name__}: {exc}")
        raise SolverError(f"engine '{scene.engine}' returned metrics that cannot be written: {exc}") from exc
    finish(STATUS_OK)
    return RunResult(run.path, STATUS_OK, metrics, note=note)
