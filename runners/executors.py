"""Run episodes in isolation: one fresh Python process per episode, N at a time.

libsumo allows one simulation per process and a libsumo crash takes its process down,
so every episode runs in its own child process (`run_isolated`). A segfault, a hang or
an exception in the episode becomes a result record with status "killed", "timeout" or
"error" instead of taking the sweep down. The same function runs locally
(`LocalExecutor`: a thread per running episode, each waiting on its child) and on a Dask
cluster (`DaskExecutor`: each task runs `run_isolated` inside a worker).

The child gets the job as JSON on stdin and sends the row back as JSON on its original
stdout; the episode's own stdout and stderr both go to the stderr pipe, whose tail is
kept for crash messages. Children run in their own session, so a terminal's Ctrl-C
reaches only the driver, which then kills them.
"""

from __future__ import annotations

import concurrent.futures
import json
import logging
import math
import os
import signal
import socket
import subprocess
import sys
import threading
import time
import uuid
from datetime import datetime, timezone
from typing import Any, Callable

log = logging.getLogger(__name__)

POLL_S = 0.25  # how often a waiting episode checks for a stop request [s]
STDERR_TAIL_CHARS = 2000
# Seconds past the timeout after which the child's own alarm kills it: a backstop (where
# the parent-death signal is not available) for a child whose driver was SIGKILLed.
WATCHDOG_GRACE_S = 30

_BOOTSTRAP = (
    "import json, sys\n"
    "job = json.loads(sys.stdin.read())\n"
    "sys.path[:0] = job['sys_path']\n"
    "from runners.executors import _child_main\n"
    "_child_main(job)\n"
)


class ExecutorError(RuntimeError):
    """The executor cannot start (Dask missing, scheduler unreachable)."""


def resolve(episode_fn: str) -> Callable[[dict], dict]:
    """The callable named by "package.module:function"."""
    module_name, _, attr = episode_fn.partition(":")
    if not module_name or not attr:
        raise ValueError(f"episode function {episode_fn!r}: expected 'package.module:function'")
    import importlib
    target: Any = importlib.import_module(module_name)
    for part in attr.split("."):
        target = getattr(target, part)
    return target


def _jsonable(value: Any) -> Any:
    if hasattr(value, "item"):  # numpy scalars
        return value.item()
    return str(value)


def _die_with_parent(parent_pid: int) -> None:
    """Linux: have the kernel kill this process when its parent dies (a SIGKILLed driver,
    a Dask worker killed by its nanny), so no episode outlives its sweep."""
    try:
        import ctypes
        libc = ctypes.CDLL(None, use_errno=True)
        pr_set_pdeathsig = 1
        libc.prctl(pr_set_pdeathsig, signal.SIGKILL, 0, 0, 0)
    except (OSError, AttributeError):
        return  # not Linux: the watchdog alarm is the backstop
    if os.getppid() != parent_pid:  # the parent died before prctl took effect
        os._exit(1)


def _child_main(job: dict) -> None:
    """Body of the episode process: run the episode, print one JSON record, exit."""
    import faulthandler
    import traceback

    _die_with_parent(job["parent_pid"])
    result_stream = os.fdopen(os.dup(1), "w")
    os.dup2(2, 1)  # the episode's prints (and libsumo's) go to the stderr pipe
    faulthandler.enable()
    signal.alarm(int(job["watchdog_s"]))
    try:
        row = resolve(job["episode_fn"])(job["config"])
        if not isinstance(row, dict):
            raise TypeError(f"episode function returned {type(row).__name__}, not a dict")
        record = {"ok": True, "row": row}
    except BaseException as exc:  # the sweep turns any failure into an "error" row
        traceback.print_exc()
        record = {"ok": False, "error": f"{type(exc).__name__}: {exc}"}
    result_stream.write(json.dumps(record, default=_jsonable))
    result_stream.flush()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(0)  # skip interpreter teardown: a simulator's atexit hooks may crash it


def _kill_group(proc: subprocess.Popen) -> None:
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except (ProcessLookupError, PermissionError):
        pass


def _tail(text: str) -> str:
    return text[-STDERR_TAIL_CHARS:]


def _telling_line(stderr: str) -> str:
    """The stderr line that best says why a process died: Python's fatal-error line, else
    the last line that is not part of a traceback."""
    lines = [line.rstrip() for line in stderr.splitlines() if line.strip()]
    fatal = [line for line in lines if line.startswith("Fatal Python error")]
    plain = [line for line in lines if not line[0].isspace()
             and not line.startswith(("Current thread", "Thread 0x", "Traceback"))]
    return (fatal or plain or [""])[-1]


def _signal_name(number: int) -> str:
    try:
        return signal.Signals(number).name
    except ValueError:
        return f"signal {number}"


def run_isolated(config: dict, episode_fn: str, timeout_s: float,
                 should_stop: Callable[[], bool] | None = None) -> dict:
    """Run `episode_fn(config)` in a fresh Python process and describe what happened.

    Returns a record: status ("ok", "killed", "error", "timeout" or "stopped"), error
    (message or ""), row (the episode's dict, or None), host, started_at (ISO UTC),
    wall_s and stderr_tail (for failures). "stopped" means `should_stop()` turned true and
    the process was killed; such a record must not be written.
    """
    started_at = datetime.now(timezone.utc).isoformat(timespec="seconds")
    t0 = time.monotonic()
    base = {"row": None, "error": "", "host": socket.gethostname(),
            "started_at": started_at, "stderr_tail": ""}

    def finish(status: str, **fields: Any) -> dict:
        return {**base, "status": status, "wall_s": round(time.monotonic() - t0, 3),
                **fields}

    if should_stop is not None and should_stop():
        return finish("stopped")
    job = {"config": config, "episode_fn": episode_fn,
           "sys_path": [p or os.getcwd() for p in sys.path],
           "watchdog_s": math.ceil(timeout_s) + WATCHDOG_GRACE_S, "parent_pid": os.getpid()}
    env = dict(os.environ)
    for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
        env.setdefault(var, "1")  # N episode processes share N cores
    proc = subprocess.Popen([sys.executable, "-c", _BOOTSTRAP], stdin=subprocess.PIPE,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            start_new_session=True, env=env, encoding="utf-8",
                            errors="replace")
    deadline = t0 + timeout_s
    payload: str | None = json.dumps(job)
    outcome = None
    try:
        while True:
            wait_s = max(0.0, min(POLL_S, deadline - time.monotonic()))
            try:
                out, err = proc.communicate(payload, timeout=wait_s)
                break
            except subprocess.TimeoutExpired:
                payload = None  # already sent; communicate() must not send it again
                if should_stop is not None and should_stop():
                    outcome = "stopped"
                elif time.monotonic() >= deadline:
                    outcome = "timeout"
                else:
                    continue
                _kill_group(proc)
                out, err = proc.communicate()
                break
    except BaseException:
        _kill_group(proc)
        proc.wait()
        raise
    if outcome == "stopped":
        return finish("stopped")
    if outcome == "timeout":
        return finish("timeout", stderr_tail=_tail(err),
                      error=f"no result within timeout_s={timeout_s:g}; process killed")
    code = proc.returncode
    if code == 0:
        try:
            record = json.loads(out)
        except ValueError:
            record = None
        if isinstance(record, dict) and record.get("ok"):
            return finish("ok", row=record["row"])
        if isinstance(record, dict):
            return finish("error", error=str(record.get("error", "")), stderr_tail=_tail(err))
    last = _telling_line(err)
    why = (f"killed by {_signal_name(-code)} (return code {code})" if code < 0
           else f"exited with code {code} without a result")
    return finish("killed", error=why + (f"; stderr: {last[:300]}" if last else ""),
                  stderr_tail=_tail(err))


class LocalExecutor:
    """Up to `workers` episode processes at once on this machine.

    `submit(job_id, config, episode_fn, timeout_s)`; `poll(timeout_s)` returns the
    (job_id, record) pairs finished since the last call; `stop()` kills running episodes
    and drops the queued ones.
    """

    def __init__(self, workers: int):
        if workers < 1:
            raise ValueError(f"workers must be >= 1, got {workers}")
        self._pool = concurrent.futures.ThreadPoolExecutor(workers, "episode")
        self._stop = threading.Event()
        self._pending: dict[concurrent.futures.Future, Any] = {}

    def submit(self, job_id: Any, config: dict, episode_fn: str, timeout_s: float) -> None:
        future = self._pool.submit(run_isolated, config, episode_fn, timeout_s,
                                   self._stop.is_set)
        self._pending[future] = job_id

    def poll(self, timeout_s: float) -> list[tuple[Any, dict]]:
        done, _ = concurrent.futures.wait(self._pending, timeout_s,
                                          concurrent.futures.FIRST_COMPLETED)
        return [(self._pending.pop(f), f.result()) for f in done]

    def __len__(self) -> int:
        return len(self._pending)

    def stop(self) -> None:
        self._stop.set()
        self._pool.shutdown(wait=True, cancel_futures=True)
        self._pending.clear()

    def close(self) -> None:
        self._pool.shutdown(wait=True)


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


def _run_on_worker(config: dict, episode_fn: str, timeout_s: float, stop_name: str) -> dict:
    return run_isolated(config, episode_fn, timeout_s, _DaskStopFlag(stop_name))


class DaskExecutor:
    """The same episodes as tasks on a Dask distributed cluster at `address`.

    Each task runs `run_isolated` in a worker, so an episode still gets its own process;
    the driver gathers results as they complete and writes them itself.
    """

    def __init__(self, address: str):
        try:
            import distributed
        except ImportError:
            raise ExecutorError("a --scheduler needs Dask distributed: "
                                "pip install raqmdp[dask]") from None
        try:
            # Connect timeout: dask config distributed.comm.timeouts.connect (30 s).
            self._client = distributed.Client(address)
        except (OSError, TimeoutError) as exc:
            raise ExecutorError(f"cannot reach Dask scheduler {address}: {exc}") from None
        self._stop_name = f"raqmdp-stop-{uuid.uuid4().hex}"
        self._stop_event = distributed.Event(self._stop_name, client=self._client)
        self._completed = distributed.as_completed()
        self._pending: dict[Any, Any] = {}

    def submit(self, job_id: Any, config: dict, episode_fn: str, timeout_s: float) -> None:
        future = self._client.submit(_run_on_worker, config, episode_fn, timeout_s,
                                     self._stop_name, pure=False)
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
                record = {"status": "killed", "row": None, "host": "", "started_at": "",
                          "wall_s": "", "stderr_tail": "",
                          "error": f"dask task failed: {type(exc).__name__}: {exc}"}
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
        self._client.close()
