"""Pairs in isolated worker processes: both cores used, and an engine that crashes or hangs fails only its pair.

:func:`run_pairs` keeps up to ``jobs`` worker processes (``spawn``: nothing of the parent's engines is shared),
each running one :class:`~unicycle_xval.judge.pairs.PairTask` at a time with its own plants, built once and reset
for each run, exactly as the serial path does: the results are the same bit for bit whatever ``jobs`` is, and come
back in the tasks' order. A worker that dies (a signal, ``abort()``, out of memory) or runs a pair past
``timeout`` seconds is replaced, and that pair is ``failed`` with the cause ``engine-failed`` and why. On Ctrl-C or
SIGTERM (a ``KeyboardInterrupt`` here) every worker is killed before the interrupt goes on. A worker that exits
with an error before its loop begins (it never says :data:`READY`: e.g. a calling script without an ``if __name__
== "__main__":`` guard, which the spawned process imports again) raises a RuntimeError that says so: no pair could
run anywhere.
"""

from __future__ import annotations

import multiprocessing
import signal
import time
import traceback
from multiprocessing.connection import Connection, wait
from typing import Callable, Iterable

from .metrics import FAILED_METRICS
from .pairs import PairRunner
from .results import PairResult

#: How long the parent waits for any worker's message before it looks at the clock again [s].
POLL_S = 0.2
#: A worker's first message: it has started (a process that dies before it is one that could not start).
READY = "ready"


def _worker(conn: Connection) -> None:
    """A worker's loop: receive a task, send back its result, until told to stop (None)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # the parent decides when to stop

    runner = None
    try:
        conn.send(READY)
        while True:
            task = conn.recv()
            if task is None:
                return
            if runner is None:
                runner = PairRunner(task.options)
            try:
                result = runner.run(task)
            except BaseException as exc:  # _pair catches the engines' errors; this is the harness's own
                result = _failed(task, f"worker error: {type(exc).__name__}: {exc}\n{traceback.format_exc()}")
            conn.send(result)
    except (EOFError, KeyboardInterrupt):
        return
    finally:
        if runner is not None:
            runner.close()


def _failed(task, why: str) -> PairResult:
    return PairResult(task.scenario.name, task.simulator, task.reference, "failed", "agree",
                      metrics=dict(FAILED_METRICS), diagnosis=why, causes=["engine-failed"])


def _death(exitcode: int | None) -> str:
    if exitcode is not None and exitcode < 0:
        try:
            name = signal.Signals(-exitcode).name
        except ValueError:
            name = f"signal {-exitcode}"
        return f"the engine's worker process died of {name} (signal {-exitcode})"
    return f"the engine's worker process exited with code {exitcode}"


class _Worker:
    def __init__(self, ctx) -> None:
        self.conn, child = ctx.Pipe()
        self.process = ctx.Process(target=_worker, args=(child,), daemon=True)
        self.process.start()
        child.close()
        self.task = None
        self.started = 0.0
        self.ready = False  # its READY received

    def give(self, task) -> None:
        self.task, self.started = task, time.monotonic()
        try:
            self.conn.send(task)
            return
        except OSError:  # BrokenPipeError: the process is gone before it took this task
            pass
        self.process.join(timeout=10)
        self.not_started()  # (outside the handler: the one error said, not the broken pipe under it)
        # otherwise it died idle (killed from outside): the loop sees it dead and fails this task with why

    def not_started(self) -> None:
        """Raise if the process exited with an error before its loop began (it never said READY): its start
        itself failed, so no pair can run on any worker. (Killed by a signal as it started, it is a pair's
        worker dying: that pair fails, and the run goes on.)"""
        code = self.process.exitcode
        if not self.ready and code is not None and code > 0:
            raise RuntimeError(
                f"a worker process exited as it started (exit code {code}), before it took a pair (its error is "
                "above): with jobs > 1 the pairs run on spawned processes, which import the calling script again, "
                "so a script that runs the comparison must do so under `if __name__ == \"__main__\":` (Python's "
                "multiprocessing, \"safe importing of main module\"); or use jobs=1")

    def kill(self) -> None:
        if self.process.is_alive():
            self.process.kill()
        self.process.join(timeout=10)
        self.conn.close()

    def stop(self) -> None:
        try:
            self.conn.send(None)
        except (OSError, ValueError):
            pass
        self.process.join(timeout=10)
        if self.process.is_alive():
            self.kill()
        else:
            self.conn.close()


def run_pairs(tasks: Iterable, *, jobs: int, timeout: float | None = None,
              progress: Callable[[str], None] | None = None) -> list[PairResult]:
    """Every task's result, in the tasks' order, from up to ``jobs`` worker processes (see the module
    docstring). ``tasks`` may be an iterator: the next task is drawn from it while the workers are busy, so what
    it computes to make a task (the comparison's references) overlaps their pairs."""
    ctx = multiprocessing.get_context("spawn")
    source = iter(tasks)
    order: list = []  # the tasks drawn so far, in order
    pending: list = []  # drawn and not yet given, first out first
    exhausted = False

    def draw() -> bool:
        nonlocal exhausted
        task = None if exhausted else next(source, None)
        if task is None:
            exhausted = True
            return False
        order.append(task)
        pending.insert(0, task)
        return True

    results: dict[int, PairResult] = {}
    workers: list[_Worker] = []

    def done(task, result: PairResult) -> None:
        results[task.index] = result
        if progress:
            progress(f"{task.scenario.name} / {task.simulator}")

    try:
        while True:
            while sum(w.task is not None for w in workers) < jobs and (pending or draw()):
                idle = next((w for w in workers if w.task is None), None)
                if idle is None:
                    idle = _Worker(ctx)
                    workers.append(idle)
                idle.give(pending.pop())
            if not pending:
                draw()  # the next one now, while every worker is busy
            busy = [w for w in workers if w.task is not None]
            if not busy:
                if pending:
                    continue
                break
            ready = wait([w.conn for w in busy] + [w.process.sentinel for w in busy], timeout=POLL_S)
            for w in busy:
                if w.conn in ready or w.conn.poll():
                    try:
                        result = w.conn.recv()
                    except (EOFError, OSError):
                        result = None
                    if result == READY:
                        w.ready = True
                        continue
                    if result is not None:
                        task, w.task = w.task, None
                        done(task, result)
                        continue
                if not w.process.is_alive() or w.process.sentinel in ready and w.conn not in ready:
                    w.process.join(timeout=1)
                    try:
                        if not w.ready and w.conn.poll(0):  # its READY still unread: it did start
                            w.ready = w.conn.recv() == READY
                    except (EOFError, OSError):
                        pass
                    w.not_started()
                    task, w.task = w.task, None
                    w.kill()
                    workers.remove(w)
                    done(task, _failed(task, _death(w.process.exitcode)))
                elif timeout is not None and time.monotonic() - w.started > timeout:
                    task, w.task = w.task, None
                    w.kill()
                    workers.remove(w)
                    done(task, _failed(task, f"the pair did not finish within {timeout:g} s (--pair-timeout): "
                                             "its worker process was killed"))
    except BaseException:
        for w in workers:
            w.kill()
        raise
    for w in workers:
        w.stop()
    return [results[t.index] for t in order]
