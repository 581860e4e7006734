"""The IMU between the plant and the controller: sampling, transport delay, noise and quantisation of the pitch.

It lives in the one closed loop (:func:`unicycle_xval.core.loop.simulate`), not in the engines, so every simulator's
controller sees the same kind of measurement. Sample ``j`` is taken at ``t_j = j / rate_hz``; at control tick
``k`` (``t_k = k / controller rate``) the controller reads the newest sample with ``t_j + delay_s <= t_k``. The
times are compared as exact fractions of the decimal values in the parameters (``Fraction("300.0")``), never as
floats, so a sample due exactly at a tick is never lost to round-off; each tick's comparison is done in integers over
the fractions' common denominator (the loop calls it every tick: ``Fraction`` arithmetic there cost 20 us a tick).
Before the first sample arrives the controller sees the pitch the unicycle was held at, ``phi0``.

A sample between two ticks takes the pitch from the cubic Hermite interpolant of the two ticks' pitch and pitch
rate (exact to O(h^4), ~1e-12 rad at 1 kHz), since the plants report their state only at the ticks. Noise
(white, Gaussian, one draw per sample from ``numpy.random.default_rng(seed)``) is added, then the sum is
quantised to the nearest multiple of ``quantization_rad``.
"""

from __future__ import annotations

import math
from fractions import Fraction
from typing import Sequence

import numpy as np

from .params import Params


def _exact(value: float) -> Fraction:
    """The decimal a parameter was written as, exactly (``0.005`` is 1/200, not the nearest binary fraction)."""
    return Fraction(repr(float(value)))


class Sensor:
    """The pitch the controller reads at each tick; built per run (its noise stream starts at the seed)."""

    def __init__(self, params: Params, phi0: float) -> None:
        s = params.sensor
        self._rc = _exact(params.controller.rate_hz)
        self._rs = self._rc if s.rate_hz is None else _exact(s.rate_hz)
        self._delay = _exact(s.delay_s)
        self._h = float(1 / self._rc)
        self._sigma, self._q = s.noise_phi_rad, s.quantization_rad
        self._rng = np.random.default_rng(s.seed)
        self._noise: list[float] = []
        self._phi0 = phi0
        self._last: tuple[int, float] | None = None
        # newest: j = floor((k / rc - delay) rs) with rc = a/b, rs = c/d, delay = e/f, over one denominator:
        # floor(((k b f - e a) c) / (a f d)); the sample's tick position j rc / rs = (j a d) / (b c).
        a, b = self._rc.numerator, self._rc.denominator
        c, d = self._rs.numerator, self._rs.denominator
        e, f = self._delay.numerator, self._delay.denominator
        self._k_num, self._k_off, self._k_den = b * f * c, e * a * c, a * f * d
        self._j_num, self._j_den = a * d, b * c

    def newest(self, k: int) -> int | None:
        """Index of the newest sample in hand at tick ``k``, or None before the first arrives."""
        j = (k * self._k_num - self._k_off) // self._k_den  # floor, exactly (integers; the denominator > 0)
        return j if j >= 0 else None

    def read(self, k: int, states: Sequence[Sequence[float]]) -> float:
        """The pitch [rad] the controller reads at tick ``k``; ``states[i]`` is (theta, phi, theta_dot, phi_dot)
        at tick i, for every i <= k."""
        j = self.newest(k)
        if j is None:
            return self._phi0
        if self._last is not None and self._last[0] == j:
            return self._last[1]
        value = self._pitch_at(j * self._j_num, self._j_den, states)
        if self._sigma > 0.0:
            while len(self._noise) <= j:
                self._noise.extend(self._rng.normal(0.0, self._sigma, 256).tolist())
            value += self._noise[j]
        if self._q > 0.0:
            value = self._q * math.floor(value / self._q + 0.5)
        self._last = (j, value)
        return value

    def _pitch_at(self, num: int, den: int, states: Sequence[Sequence[float]]) -> float:
        """The pitch at fractional tick position ``num / den`` (a sample time times the control rate)."""
        i, rest = divmod(num, den)
        s = rest / den  # correctly rounded, as float(Fraction(rest, den))
        if s == 0.0:
            return float(states[i][1])
        p0, v0, p1, v1 = states[i][1], states[i][3], states[i + 1][1], states[i + 1][3]
        h = self._h
        s2, s3 = s * s, s * s * s
        return ((2 * s3 - 3 * s2 + 1) * p0 + (s3 - 2 * s2 + s) * h * v0 + (-2 * s3 + 3 * s2) * p1
                + (s3 - s2) * h * v1)
