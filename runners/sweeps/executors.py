"""Run episodes isolated from the driver: in warm worker processes, N at a time.

A segfault, a hang or an exception in an episode becomes a result record with status
"killed", "timeout" or "error" instead of taking the sweep down (`runners.sweeps.worker`). The
same workers run locally (`LocalExecutor`: a thread per concurrent episode, each owning
one warm worker process) and on a Dask cluster (`DaskExecutor`: each Dask worker thread
owns one warm worker process and runs its tasks in it).
"""

from __future__ import annotations

import concurrent.futures
import logging
import threading
import time
import uuid
from typing import Any, Callable

from .worker import DEFAULT_MAX_EPISODES, WorkerProcess, resolve

__all__ = [
    "DaskExecutor",
    "ExecutorError",
    "LocalExecutor",
    "release_workers",
    "resolve",
    "run_in_worker",
]

log = logging.getLogger(__name__)


class ExecutorError(RuntimeError):
    """The executor cannot start (Dask missing, scheduler unreachable)."""


class _Workers:
    """One `WorkerProcess` per thread that asks, all of them killable at once."""

    def __init__(self, max_episodes: int):
        self.max_episodes = max_episodes
        self._local = threading.local()
        self._all: list[WorkerProcess] = []
        self._lock = threading.Lock()

    def mine(self) -> WorkerProcess:
        worker = getattr(self._local, "worker", None)
        if worker is None:
            worker = self._local.worker = WorkerProcess(self.max_episodes)
            with self._lock:
                self._all.append(worker)
        return worker

    def kill_all(self) -> None:
        with self._lock:
            workers, self._all = self._all, []
        for worker in workers:
            worker.kill()


# Dask: one set of workers per Dask worker process, reused by its tasks (keyed by the
# max_episodes setting, which a sweep fixes for all its tasks).
_DASK_WORKERS: dict[int, _Workers] = {}
_DASK_LOCK = threading.Lock()


def release_workers() -> None:
    """Kill this (Dask) process's warm worker processes; the next task starts fresh ones.
    Run on every Dask worker when a sweep ends, so no worker keeps code of an older sweep
    loaded or holds memory between sweeps."""
    with _DASK_LOCK:
        sets = list(_DASK_WORKERS.values())
        _DASK_WORKERS.clear()
    for workers in sets:
        workers.kill_all()


def run_in_worker(
    config: dict,
    episode_fn: str,
    timeout_s: float,
    should_stop: Callable[[], bool] | None = None,
    max_episodes: int = DEFAULT_MAX_EPISODES,
) -> dict:
    """Run one episode in this thread's warm worker process of this (Dask) process."""
    with _DASK_LOCK:
        workers = _DASK_WORKERS.setdefault(max_episodes, _Workers(max_episodes))
    return workers.mine().run(config, episode_fn, timeout_s, should_stop)


class LocalExecutor:
    """Up to `workers` episodes at once on this machine, each in a warm worker process.

    `submit(job_id, config, episode_fn, timeout_s)`; `poll(timeout_s)` returns the
    (job_id, record) pairs finished since the last call; `stop()` kills running episodes
    and drops the queued ones. max_episodes: episodes per worker process before it is
    replaced (1: a fresh process per episode).
    """

    def __init__(self, workers: int, max_episodes: int = DEFAULT_MAX_EPISODES):
        if workers < 1:
            raise ValueError(f"workers must be >= 1, got {workers}")
        self._pool = concurrent.futures.ThreadPoolExecutor(workers, "episode")
        self._stop = threading.Event()
        self._workers = _Workers(max_episodes)
        self._pending: dict[concurrent.futures.Future, Any] = {}

    def _run(self, config: dict, episode_fn: str, timeout_s: float) -> dict:
        return self._workers.mine().run(config, episode_fn, timeout_s, self._stop.is_set)

    def submit(self, job_id: Any, config: dict, episode_fn: str, timeout_s: float) -> None:
        future = self._pool.submit(self._run, config, episode_fn, timeout_s)
        self._pending[future] = job_id

    def poll(self, timeout_s: float) -> list[tuple[Any, dict]]:
        done, _ = concurrent.futures.wait(
            self._pending, timeout_s, concurrent.futures.FIRST_COMPLETED
        )
        return [(self._pending.pop(f), f.result()) for f in done]

    def __len__(self) -> int:
        return len(self._pending)

    def stop(self) -> None:
        self._stop.set()
        self._pool.shutdown(wait=True, cancel_futures=True)
        self._pending.clear()
        self._workers.kill_all()

    def close(self) -> None:
        self._pool.shutdown(wait=True)
        self._workers.kill_all()


class _DaskStopFlag:
    """Picklable should_stop for Dask tasks: a named distributed.Event, checked every 2 s."""

    def __init__(self, name: str):
        self.name = name
        self._checked_at = 0.0
        self._value = False

    def __call__(self) -> bool:
        now = time.monotonic()
        if not self._value and now - self._checked_at >= 2.0:
            self._checked_at = now
            try:
                import distributed

                self._value = distributed.Event(self.name).is_set()
            except Exception:  # no scheduler reachable: keep running, the timeout holds
                self._value = False
        return self._value


def _run_on_worker(
    config: dict,
    episode_fn: str,
    timeout_s: float,
    stop_name: str,
    max_episodes: int = DEFAULT_MAX_EPISODES,
) -> dict:
    return run_in_worker(config, episode_fn, timeout_s, _DaskStopFlag(stop_name), max_episodes)


class DaskExecutor:
    """The same episodes as tasks on a Dask distributed cluster at `address`.

    Each task runs in its Dask worker thread's warm worker process; the driver gathers
    results as they complete and writes them itself.
    """

    def __init__(self, address: str, max_episodes: int = DEFAULT_MAX_EPISODES):
        try:
            import distributed
        except ImportError:
            raise ExecutorError(
                "a --scheduler needs Dask distributed: pip install raqmdp[dask]"
            ) from None
        try:
            # Connect timeout: dask config distributed.comm.timeouts.connect (30 s).
            self._client = distributed.Client(address)
        except (OSError, TimeoutError) as exc:
            raise ExecutorError(f"cannot reach Dask scheduler {address}: {exc}") from None
        self._max_episodes = max_episodes
        self._stop_name = f"raqmdp-stop-{uuid.uuid4().hex}"
        self._stop_event = distributed.Event(self._stop_name, client=self._client)
        self._completed = distributed.as_completed()
        self._pending: dict[Any, Any] = {}

    def submit(self, job_id: Any, config: dict, episode_fn: str, timeout_s: float) -> None:
        future = self._client.submit(
            _run_on_worker,
            config,
            episode_fn,
            timeout_s,
            self._stop_name,
            self._max_episodes,
            pure=False,
        )
        self._pending[future] = job_id
        self._completed.add(future)

    def poll(self, timeout_s: float) -> list[tuple[Any, dict]]:
        batch = self._completed.next_batch(block=False) if self._pending else []
        if not batch:
            time.sleep(timeout_s)
            return []
        results = []
        for future in batch:
            job_id = self._pending.pop(future)
            try:
                record = future.result()
            except Exception as exc:  # the task itself failed (e.g. its worker died)
                record = {
                    "status": "killed",
                    "row": None,
                    "host": "",
                    "started_at": "",
                    "wall_s": "",
                    "stderr_tail": "",
                    "error": f"dask task failed: {type(exc).__name__}: {exc}",
                }
            results.append((job_id, record))
        return results

    def __len__(self) -> int:
        return len(self._pending)

    def stop(self) -> None:
        try:
            self._stop_event.set()
            self._client.cancel(list(self._pending))
        finally:
            self._pending.clear()
            self.close()

    def close(self) -> None:
        try:
            self._client.run(release_workers)
        except Exception as exc:  # a cluster going away takes its workers with it
            log.debug("could not release the warm workers on the cluster: %s", exc)
        finally:
            self._client.close()
