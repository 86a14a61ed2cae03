"""Warm episode processes: each loads Python, numba's cache and libsumo once and runs many
episodes, one at a time; a segfault or a hang still becomes a failure record.

libsumo runs one simulation per process but closes and starts again in the same process,
and an episode's row depends only on its config (every random stream comes from its
seed), so a process can run episode after episode and give the rows a fresh process
gives. What cannot be shared is a crash: a worker that dies (signal, segfault, exit) or
overruns the timeout is killed, its episode gets a "killed" or "timeout" record, and the
next episode starts a fresh worker. After an episode that raised ("error"), and after
`max_episodes`, the worker is replaced too, so that no state left by a failure reaches
the next episode.

Protocol: the driver writes one JSON line per job on the worker's stdin and reads one
JSON line per result from the worker's original stdout; the episode's own stdout and
stderr go to the stderr pipe, which a thread drains (its tail goes into crash messages).
Workers run in their own session (a terminal's Ctrl-C reaches only the driver) and die
with the thread that started them (Linux `PR_SET_PDEATHSIG`; elsewhere an alarm at
timeout + 30 s per episode).
"""

from __future__ import annotations

import json
import logging
import math
import os
import select
import signal
import socket
import subprocess
import sys
import threading
import time
from datetime import datetime, timezone
from typing import Any, Callable

log = logging.getLogger(__name__)

POLL_S = 0.25  # how often a waiting driver thread checks for a stop request [s]
STARTUP_TIMEOUT_S = 300.0  # a worker must be ready (imports done) within this [s]
STDERR_TAIL_CHARS = 2000
# Seconds past the timeout after which the worker's own alarm kills it: a backstop (where
# the parent-death signal is not available) for a worker whose driver was SIGKILLed.
WATCHDOG_GRACE_S = 30
DEFAULT_MAX_EPISODES = 500  # episodes per worker before it is replaced (bounds leaks)

_BOOTSTRAP = (
    "import json, sys\n"
    "init = json.loads(sys.stdin.readline())\n"
    "sys.path[:0] = init['sys_path']\n"
    f"from {__package__}.worker import _worker_main\n"  # runners or raqmdp.runners
    "_worker_main(init)\n"
)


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


def _worker_main(init: dict) -> None:
    """Body of a worker process: preload, then run jobs from stdin until it closes."""
    import faulthandler
    import traceback

    _die_with_parent(init["parent_pid"])
    results = os.fdopen(os.dup(1), "w")
    os.dup2(2, 1)  # the episodes' prints (and libsumo's) go to the stderr pipe
    faulthandler.enable()
    signal.alarm(STARTUP_TIMEOUT_S_INT)
    try:
        resolve(init["episode_fn"])  # imports the episode's modules before the clock runs
        from . import scenarios  # noqa: F401 - scenario_hash's imports, off the clock too
    except BaseException:
        traceback.print_exc()  # the job that follows reports the failure itself
    signal.alarm(0)
    results.write('{"ready": true}\n')
    results.flush()
    for line in sys.stdin:
        job = json.loads(line)
        signal.alarm(int(job["watchdog_s"]))
        try:
            before = scenario_hash(job["config"])
            row = resolve(job["episode_fn"])(job["config"])
            if not isinstance(row, dict):
                raise TypeError(f"episode function returned {type(row).__name__}, not a dict")
            record = {
                "ok": True,
                "row": row,
                "scenario_hashes": [before, scenario_hash(job["config"])],
            }
        except BaseException as exc:  # the sweep turns any failure into an "error" row
            traceback.print_exc()
            record = {"ok": False, "error": f"{type(exc).__name__}: {exc}"}
        signal.alarm(0)
        sys.stdout.flush()
        sys.stderr.flush()
        results.write(json.dumps(record, default=_jsonable) + "\n")
        results.flush()
    os._exit(0)  # skip interpreter teardown: a simulator's atexit hooks may crash it


STARTUP_TIMEOUT_S_INT = int(STARTUP_TIMEOUT_S) + WATCHDOG_GRACE_S


def scenario_hash(config: dict) -> str | None:
    """The content hash of the config's scenario as the episode finds it (before it loads
    its files, and again after it ran), None if it cannot be identified."""
    try:
        from .scenarios import identify

        return identify(config["scenario"]).hash
    except Exception:
        return None


def _telling_line(stderr: str) -> str:
    """The stderr line that best says why a process died: Python's fatal-error line, else
    the last line that is not part of a traceback."""
    lines = [line.rstrip() for line in stderr.splitlines() if line.strip()]
    fatal = [line for line in lines if line.startswith("Fatal Python error")]
    plain = [
        line
        for line in lines
        if not line[0].isspace()
        and not line.startswith(("Current thread", "Thread 0x", "Traceback"))
    ]
    return (fatal or plain or [""])[-1]


def _signal_name(number: int) -> str:
    try:
        return signal.Signals(number).name
    except ValueError:
        return f"signal {number}"


class WorkerProcess:
    """One warm worker process, used by one driver thread at a time.

    `run(config, episode_fn, timeout_s, should_stop)` returns a result record (see
    `run`); the process is started on first use and replaced after a failure or after
    `max_episodes` episodes (1: a fresh process per episode).
    """

    def __init__(self, max_episodes: int = DEFAULT_MAX_EPISODES):
        if max_episodes < 1:
            raise ValueError(f"max_episodes must be >= 1, got {max_episodes}")
        self.max_episodes = max_episodes
        self._proc: subprocess.Popen | None = None
        self._episodes = 0
        self._buffer = b""
        self._stderr: list[str] = []
        self._stderr_lock = threading.Lock()

    # ----------------------------------------------------------------- process

    def _start(self, episode_fn: str) -> None:
        env = dict(os.environ)
        for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
            env.setdefault(var, "1")  # N worker processes share N cores
        proc = subprocess.Popen(
            [sys.executable, "-c", _BOOTSTRAP],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            stderr=subprocess.PIPE,
            start_new_session=True,
            env=env,
        )
        self._proc, self._episodes, self._buffer = proc, 0, b""
        with self._stderr_lock:
            self._stderr = []
        threading.Thread(
            target=self._drain, args=(proc,), daemon=True, name=f"worker-stderr-{proc.pid}"
        ).start()
        init = {
            "sys_path": [p or os.getcwd() for p in sys.path],
            "parent_pid": os.getpid(),
            "episode_fn": episode_fn,
        }
        proc.stdin.write((json.dumps(init) + "\n").encode())
        proc.stdin.flush()

    def _drain(self, proc: subprocess.Popen) -> None:
        try:
            for chunk in iter(lambda: proc.stderr.read1(65536), b""):
                text = chunk.decode("utf-8", errors="replace")
                with self._stderr_lock:
                    if proc is self._proc:
                        self._stderr.append(text)
                        if sum(len(t) for t in self._stderr) > 4 * STDERR_TAIL_CHARS:
                            self._stderr = ["".join(self._stderr)[-2 * STDERR_TAIL_CHARS :]]
        finally:
            proc.stderr.close()

    def _stderr_tail(self) -> str:
        time.sleep(0.05)  # let the drain thread catch the last words of a dying worker
        with self._stderr_lock:
            return "".join(self._stderr)[-STDERR_TAIL_CHARS:]

    def kill(self) -> None:
        """Kill the worker (and anything it started); the next job starts a fresh one."""
        proc, self._proc = self._proc, None
        if proc is None:
            return
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass
        proc.wait()
        for stream in (proc.stdin, proc.stdout):
            try:
                stream.close()
            except OSError:
                pass

    close = kill  # a worker holds nothing worth a graceful exit

    def _read_line(
        self, deadline: float, should_stop: Callable[[], bool] | None
    ) -> tuple[str, dict | None]:
        """("ok", message) | ("eof", None) | ("timeout", None) | ("stopped", None)."""
        fd = self._proc.stdout.fileno()
        while b"\n" not in self._buffer:
            if should_stop is not None and should_stop():
                return "stopped", None
            wait_s = min(POLL_S, deadline - time.monotonic())
            if wait_s <= 0:
                return "timeout", None
            ready, _, _ = select.select([fd], [], [], wait_s)
            if ready:
                chunk = os.read(fd, 65536)
                if not chunk:
                    return "eof", None
                self._buffer += chunk
        line, _, self._buffer = self._buffer.partition(b"\n")
        try:
            message = json.loads(line)
        except ValueError:
            message = None
        return ("ok", message) if isinstance(message, dict) else ("eof", None)

    # --------------------------------------------------------------------- run

    def run(
        self,
        config: dict,
        episode_fn: str,
        timeout_s: float,
        should_stop: Callable[[], bool] | None = None,
    ) -> dict:
        """Run `episode_fn(config)` in the worker and describe what happened.

        Returns a record: status ("ok", "killed", "error", "timeout" or "stopped"), error
        (message or ""), row (the episode's dict, or None), host, started_at (ISO UTC),
        wall_s, stderr_tail (for failures) and, for "ok", scenario_hashes: the scenario's
        content hash when the episode started and when it ended. \
"stopped" means `should_stop()` turned
        true and the worker was killed; such a record must not be written.
        """
        started_at = datetime.now(timezone.utc).isoformat(timespec="seconds")
        base = {
            "row": None,
            "error": "",
            "host": socket.gethostname(),
            "started_at": started_at,
            "stderr_tail": "",
        }
        t0 = time.monotonic()

        def finish(status: str, **fields: Any) -> dict:
            if status != "ok" or self._episodes >= self.max_episodes:
                self.kill()
            return {**base, "status": status, "wall_s": round(time.monotonic() - t0, 3), **fields}

        if should_stop is not None and should_stop():
            return {**base, "status": "stopped", "wall_s": 0.0}
        try:
            if self._proc is None:
                self._start(episode_fn)
                state, _ = self._read_line(time.monotonic() + STARTUP_TIMEOUT_S, should_stop)
                if state != "ok":
                    return self._failed(state, finish, timeout_s, "while starting")
            t0 = time.monotonic()  # the worker's start is not the episode's time
            with self._stderr_lock:
                self._stderr = []
            job = {
                "config": config,
                "episode_fn": episode_fn,
                "watchdog_s": math.ceil(timeout_s) + WATCHDOG_GRACE_S,
            }
            try:
                self._proc.stdin.write((json.dumps(job) + "\n").encode())
                self._proc.stdin.flush()
            except OSError:
                return self._failed("eof", finish, timeout_s, "")
            self._episodes += 1
            state, record = self._read_line(t0 + timeout_s, should_stop)
            if state != "ok":
                return self._failed(state, finish, timeout_s, "")
        except BaseException:
            self.kill()
            raise
        if record.get("ok"):
            return finish("ok", row=record["row"], scenario_hashes=record.get("scenario_hashes"))
        return finish("error", error=str(record.get("error", "")), stderr_tail=self._stderr_tail())

    def _failed(self, state: str, finish: Callable[..., dict], timeout_s: float, when: str) -> dict:
        if state == "stopped":
            return finish("stopped")
        if state == "timeout":
            tail = self._stderr_tail()
            what = (
                f"no result within timeout_s={timeout_s:g}"
                if not when
                else f"the worker did not start within {STARTUP_TIMEOUT_S:g} s"
            )
            return finish("timeout", stderr_tail=tail, error=f"{what}; process killed")
        proc = self._proc
        try:
            code = proc.wait(timeout=5) if proc is not None else None
        except subprocess.TimeoutExpired:  # it closed its result stream but lives on
            self.kill()
            code = proc.returncode
        tail = self._stderr_tail()
        last = _telling_line(tail)
        why = (
            f"killed by {_signal_name(-code)} (return code {code})"
            if code and code < 0
            else f"exited with code {code} without a result"
        )
        if when:
            why += f" {when}"
        return finish(
            "killed", error=why + (f"; stderr: {last[:300]}" if last else ""), stderr_tail=tail
        )
