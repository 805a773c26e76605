"""The One Euro filter (Casiez, Roussel and Vogel, CHI 2012), vectorised over coordinates.

A low-pass filter whose cutoff rises with speed: little jitter when the hand is still, little lag
when it moves. :func:`one_euro_step` is the pure update; :class:`OneEuroFilter` keeps the state and
an estimate of the lag it adds (seconds), measured while the signal moves.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .options import OneEuroParams


def smoothing_factor(dt: float, cutoff: np.ndarray | float) -> np.ndarray:
    """The exponential smoothing factor of a first-order low-pass at ``cutoff`` Hz."""
    r = 2.0 * math.pi * np.asarray(cutoff, dtype=np.float64) * dt
    return r / (r + 1.0)


def one_euro_step(x: np.ndarray, x_prev: np.ndarray, dx_prev: np.ndarray, dt: float,
                  params: OneEuroParams) -> tuple[np.ndarray, np.ndarray]:
    """One filter step: returns the filtered value and its filtered derivative."""
    dx = (x - x_prev) / dt
    a_d = smoothing_factor(dt, params.d_cutoff)
    dx_hat = a_d * dx + (1.0 - a_d) * dx_prev
    cutoff = params.min_cutoff + params.beta * np.abs(dx_hat)
    a = smoothing_factor(dt, cutoff)
    return a * x + (1.0 - a) * x_prev, dx_hat


@dataclass
class OneEuroFilter:
    """Stateful One Euro filter over a vector; ``params`` may be replaced at any time."""

    params: OneEuroParams
    min_moving_speed: float = 1e-3  # units/s below which the lag is not estimated
    lag_memory: float = 0.95  # exponential memory of the lag estimate

    def __post_init__(self) -> None:
        self.reset()

    def reset(self) -> None:
        self._x: np.ndarray | None = None
        self._dx: np.ndarray | None = None
        self._t: float | None = None
        self._lag_num = 0.0
        self._lag_den = 0.0

    def __call__(self, x: np.ndarray, t: float) -> np.ndarray:
        x = np.asarray(x, dtype=np.float64)
        if self._x is None or self._t is None or t <= self._t:
            if self._x is None or self._t is None:
                self._x, self._dx, self._t = x.copy(), np.zeros_like(x), t
            return self._x.copy()
        dt = t - self._t
        y, dy = one_euro_step(x, self._x, self._dx, dt, self.params)  # type: ignore[arg-type]
        # The lag: how far behind the input the output is, divided by the output's speed
        # (a least-squares estimate over the recent past, weighted towards fast motion).
        speed2 = float(np.dot(dy, dy))
        if speed2 > self.min_moving_speed ** 2:
            err = x - y
            self._lag_num = self.lag_memory * self._lag_num + float(np.dot(err, dy))
            self._lag_den = self.lag_memory * self._lag_den + speed2
        self._x, self._dx, self._t = y, dy, t
        return y.copy()

    @property
    def lag_s(self) -> float:
        """Estimated delay the filter adds, in seconds (0 until the signal has moved)."""
        return max(0.0, self._lag_num / self._lag_den) if self._lag_den > 0 else 0.0
