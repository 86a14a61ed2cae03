"""`raqmdp run --gui --record DIR` under Xvfb: sumo-gui follows the ego, one screenshot
per decision, an MP4 at the end, and the frames show vehicles (the ego's red and the
merging vehicle's blue), not an empty view. The row is libsumo's.

Needs Xvfb (CI's .ci/run installs it); the test starts its own server on a free display.
"""

from __future__ import annotations

import csv
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from repo_paths import REPO

pytestmark = [
    pytest.mark.sumo,
    pytest.mark.skipif(
        shutil.which("Xvfb") is None, reason="Xvfb is not installed (.ci/run installs it)"
    ),
]

COMPARED = (
    "crashed",
    "v_mean_mps",
    "min_gap_m",
    "max_abs_jerk_mps3",
    "decisions",
    "end_reason",
    "sim_time_s",
)


@pytest.fixture
def display():
    number = next(n for n in range(99, 199) if not Path(f"/tmp/.X{n}-lock").exists())
    server = subprocess.Popen(
        ["Xvfb", f":{number}", "-screen", "0", "1280x800x24"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    for _ in range(100):  # until the server is up (its socket exists); not a timing check
        if Path(f"/tmp/.X11-unix/X{number}").exists():
            break
        time.sleep(0.1)
    yield f":{number}"
    server.terminate()
    server.wait()


def _run(argv: list[str], env: dict | None = None) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "runners.cli", *argv],
        capture_output=True,
        text=True,
        env=env,
        cwd=REPO,
        timeout=600,
    )


def _has(frame: np.ndarray, rgb: tuple[float, float, float]) -> int:
    return int(np.sum(np.all(np.abs(frame[..., :3] - np.array(rgb)) < 0.1, axis=-1)))


def test_gui_record_writes_frames_that_show_the_vehicles_and_an_mp4(display, tmp_path):
    import matplotlib.image

    episode = ["run", "highway-ramp", "--seed", "2", "--queries", "300", "--depth", "8"]
    record = tmp_path / "rec"
    env = {**os.environ, "DISPLAY": display}
    watched = _run(
        [
            *episode,
            "--gui",
            "--gui-delay",
            "0",
            "--record",
            str(record),
            "--out",
            str(tmp_path / "gui.csv"),
        ],
        env,
    )
    assert watched.returncode == 0, watched.stderr[-2000:]
    plain = _run([*episode, "--out", str(tmp_path / "plain.csv")])
    assert plain.returncode == 0, plain.stderr[-2000:]
    frames = sorted(record.glob("frame_*.png"))
    (gui_row,), (plain_row,) = (
        list(csv.DictReader(open(tmp_path / f))) for f in ("gui.csv", "plain.csv")
    )
    assert {k: gui_row[k] for k in COMPARED} == {k: plain_row[k] for k in COMPARED}
    assert len(frames) >= int(plain_row["decisions"]) - 1  # the last may not be drawn
    assert (record / "episode.mp4").stat().st_size > 1000
    for path in frames[1::5]:  # frame 0: drawn before the view found the ego
        frame = matplotlib.image.imread(path)
        assert frame.shape[0] > 200 and frame.shape[1] > 400
        assert _has(frame, (1.0, 0.0, 0.0)) > 100, path.name  # the ego, red, in view
        background = _has(frame, (1.0, 1.0, 1.0))
        assert background < 0.9 * frame.shape[0] * frame.shape[1], path.name  # not blank
    assert any(_has(matplotlib.image.imread(p), (0.0, 0.0, 1.0)) > 100 for p in frames)
    amber = (1.0, 176 / 255, 0.0)  # the ring around the object of interest (the merger)
    assert any(_has(matplotlib.image.imread(p), amber) > 100 for p in frames)


def test_record_without_gui_exits_2_naming_the_flag(capsys):
    from runners import cli

    assert cli.main(["run", "highway-ramp", "--record", "somewhere"]) == 2
    err = capsys.readouterr().err.strip()
    assert "--record somewhere: only with --gui" in err and len(err.splitlines()) == 1


def test_the_phantom_is_marked_while_the_object_is_unseen_and_removed_after(display, tmp_path):
    import matplotlib.image

    record = tmp_path / "rec"
    done = _run(
        [
            "run",
            "stationary-object",
            "--seed",
            "1",
            "--queries",
            "300",
            "--depth",
            "8",
            "--sensor-range-m",
            "40",
            "--gui",
            "--gui-delay",
            "0",
            "--record",
            str(record),
        ],
        {**os.environ, "DISPLAY": display},
    )
    assert done.returncode == 0, done.stderr[-2000:]
    frames = sorted(record.glob("frame_*.png"))
    magenta = [_has(matplotlib.image.imread(p), (1.0, 0.0, 1.0)) for p in frames[1:]]
    assert magenta[0] > 100  # the phantom at the range, in view before the detection
    assert magenta[-1] == 0  # the object detected: no phantom left in the belief
