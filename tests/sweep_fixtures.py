"""Fake episode functions for the sweep tests: each runs inside an episode process.

A row depends only on the config, never on the worker or the order, as the real
`runners.sweeps.episodes.run_episode` must.
"""

import csv
import hashlib
import os
import signal
import time

DEFAULTS = {"alpha": 0.0, "epsilon": 1.0, "sensor_range_m": 60.0, "queries": 20000, "depth": 15}


def _noise(config: dict) -> float:
    text = repr(sorted(config.items())).encode()
    return int(hashlib.sha256(text).hexdigest()[:8], 16) / 16**8


def ok_episode(config: dict) -> dict:
    """A deterministic row: the config (with defaults filled in) and made-up metrics."""
    row = {**DEFAULTS, **config}
    row.update(
        status="ok",
        crashed=False,
        v_mean_mps=15.0 + 10.0 * _noise(config),
        decisions=int(100 * _noise(config)),
        fake_extra_column="x",
    )
    return row


def slow_episode(config: dict) -> dict:
    """ok_episode after a short sleep, so a driver can be killed in the middle."""
    time.sleep(0.3)
    return ok_episode(config)


def segfault_on_seed_1(config: dict) -> dict:
    if config["seed"] == 1:
        os.kill(os.getpid(), signal.SIGSEGV)
    return ok_episode(config)


def hang_on_seed_1(config: dict) -> dict:
    if config["seed"] == 1:
        time.sleep(3600)
    return ok_episode(config)


def hang_leaving_pid(config: dict) -> dict:
    """Hangs after leaving its pid in $SWEEP_PID_DIR, to check that it gets killed."""
    with open(os.path.join(os.environ["SWEEP_PID_DIR"], str(os.getpid())), "w"):
        pass
    time.sleep(3600)


def raise_on_seed_1(config: dict) -> dict:
    if config["seed"] == 1:
        raise RuntimeError("planner produced NaN\nsecond line")
    return ok_episode(config)


def raise_always(config: dict) -> dict:
    raise ValueError("bad scenario")


def noisy_ok_episode(config: dict) -> dict:
    """Prints to stdout (as libsumo does) before returning: must not spoil the result."""
    print("Loading net-file ... done", flush=True)
    os.write(1, b"raw fd 1 output\n")
    return ok_episode(config)


def not_a_dict(config: dict):
    return [1, 2, 3]


def bad_bytes_then_segfault(config: dict) -> dict:
    """Writes bytes that are not UTF-8 to stderr, then crashes."""
    os.write(2, b"\xff\xfe simulator says bye\n")
    os.kill(os.getpid(), signal.SIGSEGV)


def pid_episode(config: dict) -> dict:
    """ok_episode that also reports which process ran it."""
    return {**ok_episode(config), "worker_pid": os.getpid()}


def segfault_on_seed_1_with_pid(config: dict) -> dict:
    if config["seed"] == 1:
        os.kill(os.getpid(), signal.SIGSEGV)
    return pid_episode(config)


def read_rows(path) -> list[dict]:
    """The rows of a CSV table, as dicts of strings (for the tests)."""
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def edit_scenario_episode(config: dict) -> dict:
    """ok_episode that edits its scenario's route file (a comment: new content, same
    traffic) while it runs, when its seed is $EDIT_AT_SEED."""
    if config["seed"] == int(os.environ.get("EDIT_AT_SEED", "-1")):
        routes = next(
            iter(
                sorted(
                    os.path.join(config["scenario"], name)
                    for name in os.listdir(config["scenario"])
                    if name.endswith(".rou.xml")
                )
            )
        )
        with open(routes, "a") as handle:
            handle.write(f"<!-- edited during seed {config['seed']} -->\n")
    return ok_episode(config)
