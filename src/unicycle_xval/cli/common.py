"""What every command shares: bad input as one line (exit code 2), argument parsers that say so, name checks."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..judge.config import ConfigError, check_names, positive_duration, with_duration  # noqa: F401 (re-exported)

#: The exit codes of every command, for the end of each ``--help``.
EXIT_CODES = """exit codes:
  0    every verdict is as expected (or the command did what it was asked)
  1    an unexpected discrepancy or failure was found
  2    bad input: one line on stderr names the offending thing and why
  130  interrupted (Ctrl-C or SIGTERM): the previous output is left as it was"""


#: Bad command-line input: reported as one line, exit code 2 (the library's :class:`~unicycle_xval.judge.config.ConfigError`,
#: so that what the library refuses and what the command line refuses are one kind of error).
BadInput = ConfigError


class Parser(argparse.ArgumentParser):
    """An argument parser whose errors are :class:`BadInput` (one line, no usage dump) and whose help ends with
    the exit codes."""

    def __init__(self, *args, **kwargs) -> None:
        kwargs.setdefault("formatter_class", argparse.RawDescriptionHelpFormatter)
        kwargs.setdefault("epilog", EXIT_CODES)
        super().__init__(*args, **kwargs)

    def error(self, message: str) -> None:  # one line, no usage dump
        raise BadInput(message)


def default_jobs() -> int:
    """The cores this process may run on."""
    import os

    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def jobs_or_default(jobs: int | None) -> int:
    """``--jobs``: :func:`default_jobs` when not given; :class:`BadInput` below 1."""
    jobs = default_jobs() if jobs is None else jobs
    if jobs < 1:
        raise BadInput(f"--jobs: must be a whole number >= 1, got {jobs}")
    return jobs


class Progress:
    """``[done/total] what`` on stderr as each piece of work finishes (nothing when ``quiet``)."""

    def __init__(self, total: int, quiet: bool) -> None:
        self.total, self.quiet, self.done = total, quiet, 0

    def __call__(self, what: str) -> None:
        import sys

        self.done += 1
        if not self.quiet:
            print(f"[{self.done}/{self.total}] {what}", file=sys.stderr, flush=True)


def _terminate(signum: int, frame: object) -> None:
    raise KeyboardInterrupt(f"signal {signum}")


def sigterm_as_interrupt(main):
    """Wrap a command's ``main(argv, prog)`` so that a kill (SIGTERM) unwinds like Ctrl-C: workers are stopped and
    a half-written output is removed on the way out (exit 130)."""
    import functools
    import signal

    @functools.wraps(main)
    def wrapped(*args, **kwargs):
        previous = signal.signal(signal.SIGTERM, _terminate)
        try:
            return main(*args, **kwargs)
        finally:
            signal.signal(signal.SIGTERM, previous)
    return wrapped


def out_folder(path: str) -> Path:
    """``--out`` as a path; :class:`BadInput` when it exists and is not a folder."""
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise BadInput(f"--out {out}: exists and is not a folder")
    return out


def executor(stack, kind: str, workers: int, scheduler: str | None):
    """The executor ``--executor KIND`` names, entered on ``stack`` (an ExitStack): None for serial (run in this
    process), a local process pool, or a Dask cluster's (``scheduler``: an existing one, else a local cluster)."""
    if kind == "serial":
        return None
    if kind == "process":
        from concurrent.futures import ProcessPoolExecutor

        return stack.enter_context(ProcessPoolExecutor(max_workers=workers))
    try:
        from distributed import Client, LocalCluster
    except ImportError:
        raise BadInput("--executor dask: needs Dask distributed (python -m pip install 'dask[distributed]')") from None
    if scheduler:
        client = stack.enter_context(Client(scheduler))
    else:
        cluster = stack.enter_context(LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                                                   dashboard_address=None))
        client = stack.enter_context(Client(cluster))
    return client.get_executor()
