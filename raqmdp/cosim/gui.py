"""Watching and recording an episode in sumo-gui (`raqmdp run --gui [--record DIR]`).

`GuiView` makes the view follow the ego at a readable zoom, rings the scenario's objects
of interest (amber), marks the belief's phantom objects with a point of interest (magenta)
and, with a record folder, saves one screenshot per decision (`frame_00000.png`, ...) and
at the end an MP4 of them (`episode.mp4`, FRAME_RATE frames per second: the decisions'
real time) with the ffmpeg binary that imageio-ffmpeg ships. Nothing here changes the
simulation: the episode and its row are those of libsumo.
"""

from __future__ import annotations

import importlib.resources
import logging
import subprocess
from pathlib import Path

logger = logging.getLogger(__name__)

INTEREST_RGBA = (255, 176, 0, 255)  # the ring around an object of interest
PHANTOM_RGBA = (255, 0, 255, 255)  # the point where the belief assumes a phantom
FRAME_RATE = 2  # frames per second of the MP4: one decision per 0.5 s, real time
FRAME_PATTERN = "frame_%05d.png"
VIDEO_NAME = "episode.mp4"


def settings_file() -> Path:
    """The packaged sumo-gui settings file (raqmdp/data/gui_settings.xml)."""
    return Path(str(importlib.resources.files("raqmdp") / "data" / "gui_settings.xml"))


class GuiView:
    """The view of one episode in sumo-gui. sim: the running `SumoSession` (a GUI
    backend); ego_id, interest: the ego and the objects of interest."""

    def __init__(self, sim, ego_id: str, interest: set[str]):
        backend = sim.backend
        self.sim = sim
        self.interest = set(interest)
        self.record_dir = Path(backend.record_dir) if backend.record_dir else None
        self.frames: list[Path] = []
        self._ringed: set[str] = set()
        self._markers: set[str] = set()  # the phantom markers shown now
        sim.gui_follow(ego_id, backend.zoom)
        if self.record_dir is not None:
            self.record_dir.mkdir(parents=True, exist_ok=True)
            for old in self.record_dir.glob("frame_*.png"):
                old.unlink()  # this folder's frames are this episode's

    def on_decision(self, world, belief) -> None:
        """At a decision: ring new objects of interest, move the phantom markers, and
        ask for a screenshot (sumo-gui writes it when it draws the next step)."""
        present = {v.id for v in world.others}
        for vehicle_id in (self.interest & present) - self._ringed:
            self.sim.gui_highlight(vehicle_id, INTEREST_RGBA)
            self._ringed.add(vehicle_id)
        self._mark_phantoms(belief)
        if self.record_dir is not None:
            path = self.record_dir / (FRAME_PATTERN % len(self.frames))
            self.sim.gui_screenshot(path.resolve())
            self.frames.append(path)

    def _mark_phantoms(self, belief) -> None:
        """A marker on each phantom of the belief; markers of phantoms gone are removed."""
        frame, shown = self.sim.frame, set()
        for obj in belief.objects if belief is not None else ():
            if obj.id in self.interest or not obj.id.startswith("phantom"):
                continue
            point = frame.lane_point(int(getattr(obj, "lane", 0)), float(obj.position_m))
            if point is not None:
                marker = f"raqmdp-{obj.id}"
                self.sim.gui_marker(marker, float(point[0]), float(point[1]), PHANTOM_RGBA)
                shown.add(marker)
        for marker in self._markers - shown:
            self.sim.gui_remove_marker(marker)
        self._markers = shown

    def finish(self) -> Path | None:
        """After the session closed: the MP4 of the frames written (None: no frames)."""
        if self.record_dir is None:
            return None
        written = [p for p in self.frames if p.is_file()]
        if not written:
            logger.warning("%s: sumo-gui wrote no screenshot", self.record_dir)
            return None
        return encode_video(self.record_dir, len(written))


def encode_video(folder: Path, n_frames: int, fps: int = FRAME_RATE) -> Path:
    """folder/episode.mp4 from folder/frame_00000.png ... (H.264, yuv420p; sizes rounded
    down to even numbers as the codec needs)."""
    import imageio_ffmpeg

    out = folder / VIDEO_NAME
    command = [
        imageio_ffmpeg.get_ffmpeg_exe(),
        "-y",
        "-loglevel",
        "error",
        "-framerate",
        str(fps),
        "-i",
        str(folder / FRAME_PATTERN),
        "-frames:v",
        str(n_frames),
        "-vf",
        "scale=trunc(iw/2)*2:trunc(ih/2)*2",
        "-c:v",
        "libx264",
        "-pix_fmt",
        "yuv420p",
        "-crf",
        "30",
        str(out),
    ]
    done = subprocess.run(command, capture_output=True, text=True)
    if done.returncode != 0:
        raise RuntimeError(f"ffmpeg could not write {out}: {done.stderr.strip()[-300:]}")
    return out
