"""One object's measurement noise stream (raqmdp.perception.sensor's model): the
standardized AR(1) speed bias u, the white speed noise and the position noise, three
standard normals per measurement from the object's own Generator."""

from __future__ import annotations

import math

import numpy as np

DRAW_AHEAD = 32  # a noise stream's measurements drawn at once (3 normals each)


class SpeedNoise:
    """One object's measurement noise stream: AR(1) standardized bias u, white and position.

    `draw(dt_s)` returns (u, white, position), the last two standard normals. The first draw
    is u_0 ~ N(0, 1) (stationary); afterwards u_t = phi u_{t-1} + sqrt(1 - phi^2) e_t with
    phi = exp(-dt_s / tau). Every call draws three normals.
    """

    def __init__(self, rng: np.random.Generator, corr_s: float):
        self._rng = rng
        self._corr_s = corr_s
        self._u: float | None = None
        self.standardized_bias: list[float] = []  # u_t, one per measurement
        self._drawn: list[float] = []  # normals drawn ahead, taken three at a time
        self._next = 0
        self._ar_dt = math.nan  # the last dt of `draw` and its (phi, sqrt(1 - phi^2))
        self._ar = (math.nan, math.nan)

    def _three(self) -> tuple[float, float, float]:
        """The stream's next three standard normals. Drawn DRAW_AHEAD triples at a time:
        numpy's Generator fills an array normal by normal from its bit generator (its
        ziggurat keeps no state between normals), so the block holds the normals that
        single draws of three would give, in order; the stream is this object's alone
        (tests/perception/test_perception.py checks the two equal)."""
        i = self._next
        if i == len(self._drawn):
            # tolist: the doubles as Python floats, what float() of each gave
            self._drawn, i = self._rng.standard_normal(3 * DRAW_AHEAD).tolist(), 0
        self._next = i + 3
        drawn = self._drawn
        return drawn[i], drawn[i + 1], drawn[i + 2]

    def draw(self, dt_s: float) -> tuple[float, float, float]:
        i = self._next  # _three(), without the call (every measurement of every frame)
        if i == len(self._drawn):
            e, white, position = self._three()
        else:
            self._next = i + 3
            drawn = self._drawn
            e, white, position = drawn[i], drawn[i + 1], drawn[i + 2]
        if self._u is None:
            self._u = e
        else:
            if dt_s != self._ar_dt:  # a sweep's frames share dt: _ar1 once per stream
                self._ar_dt, self._ar = dt_s, _ar1(dt_s, self._corr_s)
            phi, keep = self._ar
            self._u = phi * self._u + keep * e
        self.standardized_bias.append(self._u)
        return self._u, white, position


_AR1: dict[tuple[float, float], tuple[float, float]] = {}  # (dt, tau) -> (phi, sqrt(1-phi^2))


def _ar1(dt_s: float, corr_s: float) -> tuple[float, float]:
    """phi = exp(-dt / tau) and sqrt(1 - phi^2), computed once per (dt, tau): every
    frame of a sweep has the same dt (the same doubles as computing them each draw)."""
    pair = _AR1.get((dt_s, corr_s))
    if pair is None:
        if len(_AR1) >= 4096:
            _AR1.clear()
        phi = math.exp(-dt_s / corr_s)
        pair = _AR1[dt_s, corr_s] = (phi, math.sqrt(1.0 - phi * phi))
    return pair
