"""Standard normal draws in blocks from one injected ``numpy.random.Generator``. Pure.

A numpy call costs about 1 µs whatever its size, so a source that needs a few normals per step draws a block of
them at once and hands them out in order. numpy's Generator produces the same sequence whether it is asked for
n values once or for one value n times, so a source reading its own stream this way sees exactly the numbers it
would have drawn one call at a time (tests/unit/simulator/test_sensors.py checks it): a seed still reproduces a
run bit for bit.
"""
# trirotor-native: compile  (the per-step path: compiled with mypyc, docs/performance.md)
from __future__ import annotations

import numpy as np


class NormalStream:
    """``take(k)`` → (values, i): the next k standard normals are ``values[i : i + k]`` (no copy is made)."""

    __slots__ = ("_rng", "_block", "_values", "_i")

    def __init__(self, rng: np.random.Generator, block: int = 4096) -> None:
        if block < 1:
            raise ValueError(f"block = {block} must be >= 1")
        self._rng, self._block = rng, block
        self._values: list[float] = []
        self._i = 0

    def take(self, k: int) -> tuple[list[float], int]:
        i = self._i
        if i + k > len(self._values):
            left = self._values[i:]
            self._values = left + self._rng.standard_normal(max(self._block, k) - len(left)).tolist()
            i = 0
        self._i = i + k
        return self._values, i
