"""Independent runs on every core (joblib) or on a Dask cluster, with the same numbers.

Every run draws only from its own spawned seed, so runs are independent: they can go in any
order, in any process. :class:`Executor` maps a task function over a list of tasks and returns
the results **in task order** whatever order they finish in, so an experiment's numbers are
bit-identical for any ``jobs`` and on a cluster (tested).

- ``jobs=1``: in this process, one after the other (no pickling, easiest to debug);
- ``jobs=N``: joblib's process backend (loky) with ``N`` workers; ``None`` is every core;
- ``scheduler="tcp://host:8786"``: an existing Dask cluster (``pip install 'juggler[dask]'``).

Task functions must be module-level functions; their arguments are pickled with cloudpickle
(loky and Dask both use it), so learner objects, worlds and seeds travel as they are. Each
worker thread builds a world's :class:`~juggler.world.lab.Lab` once and resets it per run
(:func:`lab_for`); a reset lab runs exactly like a new one.
"""

from __future__ import annotations

import copy
import functools
import hashlib
import logging
import os
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from juggler import numerics
from juggler.experiments.results import RunResult
from juggler.learning import Learner
from juggler.robot.config import RobotConfig
from juggler.world.lab import Lab
from juggler.world.params import WorldParams

_THIS_THREAD = threading.local()
"""Each thread's labs: a Dask worker runs its tasks in threads (one per core, unless told
``--nthreads 1``), and two runs stepping one lab at once crashed MuJoCo or changed the
numbers."""


class ClusterError(RuntimeError):
    """The workers cannot be used (the Dask cluster not installed, not reachable, lost; a
    local worker process killed); one-line message. Running the command again may go on."""


class WorkerMismatchError(ClusterError):
    """A Dask worker that cannot run the tasks as this machine would (other juggler code,
    other software, a module the task needs missing there): running the command again fails
    the same way until the worker is mended."""


def lab_for(params: WorldParams) -> Lab:
    """This thread's lab of ``params`` (built on first use, then reused: every run resets
    it)."""
    labs = getattr(_THIS_THREAD, "labs", None)
    if labs is None:
        labs = _THIS_THREAD.labs = {}
    lab = labs.get(params)
    if lab is None:
        lab = labs[params] = Lab(params)
    return lab


def cpu_count() -> int:
    """Cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not on Linux
        return os.cpu_count() or 1


@dataclass(frozen=True)
class Executor:
    """Where runs go: ``jobs`` local processes (None: every core), or a Dask ``scheduler``."""

    jobs: int | None = 1
    scheduler: str | None = None

    def __post_init__(self) -> None:
        if self.jobs is not None and (isinstance(self.jobs, bool) or not isinstance(
                self.jobs, int) or self.jobs < 1):
            raise ValueError(f"jobs must be an int >= 1 (or None for every core), "
                             f"got {self.jobs!r}")
        if self.scheduler is not None and not self.scheduler.strip():
            raise ValueError("scheduler must be a Dask scheduler address, got ''")

    def check_reachable(self) -> None:
        """Raise :class:`ClusterError` now if the Dask scheduler does not answer, so that a
        command can refuse before it makes its output folder or starts its first stage."""
        if self.scheduler is not None:
            _dask_client(self.scheduler).close()

    @property
    def workers(self) -> int:
        return cpu_count() if self.jobs is None else self.jobs

    def map(self, fn: Callable[..., Any], tasks: Sequence[tuple],
            progress: Callable[[int], None] | None = None) -> list[Any]:
        """``[fn(*task) for task in tasks]``, computed here, on local workers or on the
        cluster; ``progress(n)`` after each of the ``n`` results so far."""
        tasks = list(tasks)
        if self.scheduler is not None:
            return _dask_map(self.scheduler, fn, tasks, progress)
        if self.workers == 1 or len(tasks) <= 1:
            results = []
            for task in tasks:
                results.append(fn(*task))
                if progress is not None:
                    progress(len(results))
            return results
        return _joblib_map(min(self.workers, len(tasks)), fn, tasks, progress)


_ONE_BLAS_THREAD = False


def one_blas_thread() -> None:
    """Limit this process's BLAS and OpenMP pools to one thread (once; threadpoolctl).

    The learners' least-squares and GP fits are small: the default pool (one thread per core)
    only fights the other processes for the cores. Measured on this 2-core machine, the
    polynomial's practice of 1500 hits took 32.6 s of CPU with it and 31.1 s with one thread;
    over 3000 hits 1.5x, and per hit 2.4x once another job held a core. One thread also makes
    the floating-point sums independent of the machine's core count. The command line and
    every worker process call it; the library leaves a user's own process as it is.
    """
    global _ONE_BLAS_THREAD
    if not _ONE_BLAS_THREAD:
        from threadpoolctl import threadpool_limits

        threadpool_limits(limits=1)
        _ONE_BLAS_THREAD = True


def _indexed(fn: Callable[..., Any], index: int, *args: Any) -> tuple[int, Any]:
    one_blas_thread()  # in a worker process, before its first task
    try:
        return index, fn(*args)
    except Exception as exc:
        from juggler.learning.registry import note_user_code

        note_user_code(exc)  # so that the command line can say whose bug it is
        raise


def _unpickled_indexed(payload: bytes, code: str, software: dict[str, str]) -> tuple[int, Any]:
    """A Dask task sent as one cloudpickle payload, ``(fn, index, *args)``, run only by a
    worker whose juggler is the sender's (``code``, :func:`code_fingerprint`) and whose
    software and machine code are too (``software``, ``juggler.software_versions``)."""
    import socket

    import cloudpickle

    import juggler

    here = code_fingerprint()
    if here != code:
        raise WorkerMismatchError(
            f"a Dask worker on {socket.gethostname()} runs other juggler code than this "
            f"machine (juggler {juggler.__version__}, code {here[:12]} there, {code[:12]} "
            f"here): its numbers would not be this version's; install this juggler on "
            f"every worker")
    ours = juggler.software_versions()
    differ = {name: value for name, value in software.items()
              if _comparable(name, ours.get(name)) != _comparable(name, value)}
    if differ:
        said = "; ".join(f"{name} {ours.get(name, 'none')} there, {value} here"
                         for name, value in differ.items())
        hint = ""
        if differ.keys() & {"blas_kernel", "numpy_simd"}:  # NumPy loaded before juggler
            hint = "; start the worker with " + " ".join(
                f"{name}='{value}'" for name, value in numerics.pins().items())
        raise WorkerMismatchError(
            f"a Dask worker on {socket.gethostname()} computes with other software than this "
            f"machine ({said}): its numbers would not be this machine's; install the same "
            f"versions on every worker{hint}")
    try:
        task = cloudpickle.loads(payload)
    except Exception as exc:  # a module the task's code imports (a user learner's) is missing
        raise WorkerMismatchError(
            f"a Dask worker on {socket.gethostname()} cannot load the task "
            f"({type(exc).__name__}: {exc}): install there whatever a learner's code "
            f"imports") from None
    return _indexed(*task)


def _comparable(name: str, version: str | None) -> str | None:
    """What of a ``software_versions`` entry the numbers depend on: all of it, but Python's
    patch release (3.11.7 and 3.11.9 compute alike; cloudpickle needs the same 3.11)."""
    if name == "python" and version is not None:
        return ".".join(version.split(".")[:2])
    return version


@functools.cache
def code_fingerprint() -> str:
    """sha256 of juggler's own files (its modules and built-in worlds, by relative path):
    what a worker must share with the client for the same numbers. The version number alone
    would miss an edited copy."""
    root = Path(__file__).resolve().parents[1]
    digest = hashlib.sha256()
    for path in sorted(p for p in root.rglob("*") if p.suffix in (".py", ".toml")
                       and "__pycache__" not in p.parts):
        digest.update(path.relative_to(root).as_posix().encode() + b"\0")
        digest.update(path.read_bytes() + b"\0")
    return digest.hexdigest()


def _joblib_map(jobs: int, fn, tasks, progress) -> list[Any]:
    from joblib import Parallel, delayed

    results: list[Any] = [None] * len(tasks)
    # One task per dispatch: runs differ a lot in length (a miss after 1 hit, a capped run
    # after 100), and a task is long enough (>= 0.1 s) that dispatching costs little.
    from joblib.externals.loky.process_executor import TerminatedWorkerError

    parallel = Parallel(n_jobs=jobs, backend="loky", return_as="generator_unordered",
                        batch_size=1)
    done = 0
    try:
        for index, result in parallel(delayed(_indexed)(fn, i, *task)
                                      for i, task in enumerate(tasks)):
            results[index] = result
            done += 1
            if progress is not None:
                progress(done)
    except TerminatedWorkerError:
        raise ClusterError(f"a worker process died with {len(tasks) - done} of {len(tasks)} "
                           f"tasks ({fn.__name__}) to go (killed, out of memory, or a crash "
                           f"in MuJoCo; the system's log may say which)") from None
    return results


CONNECT_TIMEOUT_S = 10.0
"""How long to try to reach a Dask scheduler before saying it cannot be reached, s."""

NO_WORKERS_TIMEOUT_S = 300.0
"""How long, s, a map waits on a cluster whose workers have all gone before it gives up: a
worker that cannot import juggler shuts itself down at its first task, and the client
waited for ever. A cluster that has had no worker yet is waited for (its workers may still
be starting, or queued as batch jobs)."""

WATCH_S = 5.0
"""How often, s, the client looks at the cluster while it waits for results."""


def _dask_client(address: str):
    """A connected ``distributed.Client``, or a one-line :class:`ClusterError`."""
    try:
        from distributed import Client
    except ImportError:
        raise ClusterError("--scheduler needs dask.distributed: pip install 'juggler[dask]'"
                           ) from None
    # Client(timeout=...) bounds the TCP connection, not the handshake that follows: at an
    # address where something else answers (the dashboard's HTTP port, next to the
    # scheduler's) it waited for ever, and bytes that are not Dask's raised from deep inside
    # (a MemoryError of 2.8 EiB). So connect in a thread, and give up after the timeout.
    made: dict[str, Any] = {}

    def connect() -> None:
        try:
            made["client"] = Client(address, timeout=CONNECT_TIMEOUT_S)
        except BaseException as exc:  # reported below, in the caller's thread
            made["error"] = exc

    thread = threading.Thread(target=connect, name="juggler-dask-connect", daemon=True)
    thread.start()
    waited_s = 2.0 * CONNECT_TIMEOUT_S  # the connection's timeout, then as long again
    thread.join(waited_s)
    if "client" in made:
        return made["client"]
    exc = made.get("error")
    if exc is None:
        raise ClusterError(f"cannot reach the Dask scheduler at {address}: something answers "
                           f"there but not as a Dask scheduler within {waited_s:g} s "
                           f"(the dashboard's port? the scheduler's is 8786 by default)")
    if isinstance(exc, OSError):
        raise ClusterError(f"cannot reach the Dask scheduler at {address}: {exc}") from None
    if isinstance(exc, (ValueError, TypeError)):  # an address Dask cannot use as given
        raise ClusterError(f"cannot connect to the Dask scheduler at {address} "
                           f"({type(exc).__name__}: {exc}); juggler connects by tcp:// with "
                           f"no security settings") from None
    raise ClusterError(f"cannot reach the Dask scheduler at {address}: what answers there is "
                       f"not a Dask scheduler (its reply raised {type(exc).__name__})") from None


def _dask_map(address: str, fn, tasks, progress) -> list[Any]:
    import juggler

    code, software = code_fingerprint(), juggler.software_versions()
    # The client logs its own "failed to reconnect" as it gives up on a lost scheduler: the
    # ClusterError below says so in the command's one line.
    client_log = logging.getLogger("distributed.client")
    level = client_log.level
    client_log.setLevel(logging.CRITICAL)
    try:
        return _dask_gather(address, code, software, fn, tasks, progress)
    finally:
        client_log.setLevel(level)


def _dask_gather(address: str, code: str, software: dict[str, str], fn, tasks,
                 progress) -> list[Any]:
    import cloudpickle

    with _dask_client(address) as client:
        # Workers there now, before any task: a worker that cannot import juggler leaves at
        # its first one, perhaps before the loop below first looks.
        had_workers = bool(client.nthreads())
        # Pickled here with cloudpickle, by value where the learner is the user's: Dask's own
        # serializer tries plain pickle first, which sends a user learner's class by
        # reference to a module (its file, loaded under a private name) no worker can import.
        keys = [f"juggler-{getattr(fn, '__name__', 'task')}-{i + 1}-of-{len(tasks)}"
                f"-{os.urandom(4).hex()}" for i in range(len(tasks))]  # named on the dashboard
        futures = [client.submit(_unpickled_indexed, cloudpickle.dumps((fn, i, *task)), code,
                                 software,
                                 key=key, pure=False)
                   for (i, task), key in zip(enumerate(tasks), keys, strict=True)]
        try:
            return _dask_results(address, client, fn, tasks, futures, keys, progress,
                                 had_workers)
        except KeyboardInterrupt:
            # Tasks not started are withdrawn; those running finish first (Dask cannot stop
            # a running task), the command's interrupt line says so.
            client.cancel([f for f in futures if not f.done()], force=True)
            raise


def _dask_results(address: str, client, fn, tasks, futures, keys, progress,
                  had_workers: bool) -> list[Any]:
    """The futures' results in the tasks' order, as they finish; a lost scheduler, a task
    that killed its workers, or a cluster left with no worker is a one-line ClusterError."""
    import asyncio
    import concurrent.futures

    from distributed import wait
    from distributed.scheduler import KilledWorker

    results: list[Any] = [None] * len(tasks)
    pending, done_count, no_workers_since = set(futures), 0, None

    def lost(exc: BaseException) -> ClusterError:
        return ClusterError(f"lost the Dask scheduler at {address} with {len(pending)} of "
                            f"{len(tasks)} tasks to go ({type(exc).__name__})")

    while pending:
        try:
            finished, pending = wait(pending, timeout=WATCH_S, return_when="FIRST_COMPLETED")
            workers = bool(finished) or bool(client.nthreads())
        except TimeoutError:  # nothing finished within WATCH_S
            finished, workers = set(), bool(client.nthreads())
        except (OSError, concurrent.futures.CancelledError, asyncio.CancelledError) as exc:
            raise lost(exc) from None
        for future in finished:
            try:
                index, result = future.result()  # a task's own error is raised as it is
            except KilledWorker:
                raise ClusterError(
                    f"task {keys.index(future.key) + 1} of {len(tasks)} ({fn.__name__}) "
                    f"killed every Dask worker that ran it (out of memory? the workers' "
                    f"logs say why)") from None
            except (concurrent.futures.CancelledError, asyncio.CancelledError) as exc:
                raise lost(exc) from None
            results[index] = result
            done_count += 1
            if progress is not None:
                progress(done_count)
        if workers:
            no_workers_since, had_workers = None, True
        elif not had_workers:
            continue  # not started yet: wait
        elif no_workers_since is None:
            no_workers_since = time.monotonic()
        elif time.monotonic() - no_workers_since > NO_WORKERS_TIMEOUT_S:
            raise ClusterError(
                f"every worker of the Dask cluster at {address} has gone, for "
                f"{NO_WORKERS_TIMEOUT_S:g} s now, with {len(pending)} of {len(tasks)} "
                f"tasks to go: start some (dask worker {address}); a worker that cannot "
                f"import juggler stops at its first task, so install juggler on every "
                f"worker")
    return results


# ---------------------------------------------------------------------- the run task
def juggling_run(params: WorldParams, learner: Learner, seed: np.random.SeedSequence,
                 max_hits: int, online_learning: bool = False,
                 config: RobotConfig | None = None) -> RunResult:
    """One juggling run with a copy of ``learner`` (the task every experiment maps)."""
    from juggler.experiments.runner import run_episode

    return run_episode(lab_for(params), copy.deepcopy(learner), seed=seed, max_hits=max_hits,
                       online_learning=online_learning, config=config)
