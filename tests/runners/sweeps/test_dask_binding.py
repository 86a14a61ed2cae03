"""Issue 21, item 9: the Dask commands of docs/sweeps.md listen on 127.0.0.1 only, the
workers' dashboards included. Starts the documented scheduler and worker (on free ports)
and reads every listening socket of their processes."""

import re
import shlex
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
from repo_paths import REPO

psutil = pytest.importorskip("psutil")
pytest.importorskip("distributed")

DOCS = REPO / "docs" / "sweeps.md"
DASK = Path(sys.executable).with_name("dask")


def documented(kind: str) -> list[str]:
    """The words of the `dask <kind>` command in docs/sweeps.md."""
    lines = [line for line in DOCS.read_text().splitlines() if line.startswith(f"dask {kind} ")]
    assert len(lines) == 1, lines
    return shlex.split(lines[0])


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def listening(proc: subprocess.Popen) -> set[tuple[str, int]]:
    found = set()
    root = psutil.Process(proc.pid)
    for p in [root, *root.children(recursive=True)]:
        try:
            found |= {
                (c.laddr.ip, c.laddr.port)
                for c in p.net_connections(kind="inet")
                if c.status == psutil.CONN_LISTEN
            }
        except psutil.Error:
            pass
    return found


def test_the_documented_dask_commands_listen_on_127_0_0_1_only(tmp_path):
    if not DASK.exists():
        pytest.skip("no dask command in this environment")
    port, dashboard = free_port(), free_port()

    def ported(words):
        text = " ".join(words).replace("8786", str(port)).replace("8787", str(dashboard))
        return [str(DASK), *shlex.split(text)[1:]]

    scheduler = subprocess.Popen(
        ported(documented("scheduler")),
        cwd=tmp_path,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    worker = None
    try:
        time.sleep(1.0)
        worker = subprocess.Popen(
            ported(documented("worker")),
            cwd=tmp_path,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        nworkers = int(re.search(r"--nworkers (\d+)", " ".join(documented("worker")))[1])
        deadline = time.monotonic() + 60
        while True:
            sockets = listening(worker)
            # each worker: its own port and its dashboard; each nanny: its port
            if len(sockets) >= 3 * nworkers or time.monotonic() > deadline:
                break
            time.sleep(0.5)
        assert len(sockets) >= 3 * nworkers, sockets
        everything = sockets | listening(scheduler)
        assert {ip for ip, _ in everything} == {"127.0.0.1"}, everything
    finally:
        for proc in (worker, scheduler):
            if proc is not None:
                proc.terminate()
        for proc in (worker, scheduler):
            if proc is not None:
                try:
                    proc.wait(timeout=30)
                except subprocess.TimeoutExpired:
                    proc.kill()
