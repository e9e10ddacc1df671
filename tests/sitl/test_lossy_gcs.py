"""MAVSDK takeoff-hover-land through a GCS link that loses 30 % of its datagrams in each direction."""
from __future__ import annotations

import asyncio
import random
import socket
import threading

import pytest

from ground.takeoff_hover_land import fly

pytestmark = [pytest.mark.sitl, pytest.mark.slow]


class LossyRelay:
    """UDP relay between the vehicle's API link and MAVSDK, dropping a share of datagrams each way (seeded)."""

    def __init__(self, listen_port: int, client_port: int, loss: float, seed: int) -> None:
        self.vehicle_side = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.vehicle_side.bind(("127.0.0.1", listen_port))  # the autopilot sends here
        self.client_side = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.client_side.bind(("127.0.0.1", 0))
        self.client = ("127.0.0.1", client_port)  # MAVSDK listens here
        self.vehicle: tuple[str, int] | None = None
        self.loss, self.rng = loss, random.Random(seed)
        self.counts = {"up": 0, "down": 0, "dropped": 0}
        self.stop = threading.Event()
        for s in (self.vehicle_side, self.client_side):
            s.settimeout(0.05)
        self.threads = [threading.Thread(target=self._pump, args=(True,), daemon=True),
                        threading.Thread(target=self._pump, args=(False,), daemon=True)]
        for t in self.threads:
            t.start()

    def _pump(self, down: bool) -> None:
        src = self.vehicle_side if down else self.client_side
        while not self.stop.is_set():
            try:
                data, addr = src.recvfrom(65535)
            except socket.timeout:
                continue
            if down:
                self.vehicle = addr
            if self.rng.random() < self.loss:
                self.counts["dropped"] += 1
                continue
            if down:
                self.client_side.sendto(data, self.client)
                self.counts["down"] += 1
            elif self.vehicle is not None:
                self.vehicle_side.sendto(data, self.vehicle)
                self.counts["up"] += 1

    def close(self) -> None:
        self.stop.set()
        for t in self.threads:
            t.join(timeout=1)
        self.vehicle_side.close()
        self.client_side.close()


def test_mavsdk_flight_through_30_percent_loss(sitl_factory):
    # GIVEN the SITL whose API link goes through a relay that drops 30 % of datagrams each way
    sitl = sitl_factory()
    client_port = sitl.api_port + 5
    relay = LossyRelay(sitl.api_port, client_port, loss=0.3, seed=7)
    try:
        # WHEN a MAVSDK script arms, takes off to 1 m, hovers 8 s and lands through it
        s = asyncio.run(fly(f"udpin://127.0.0.1:{client_port}", alt=1.0, hover_s=8.0, timeout_s=60.0))
    finally:
        relay.close()
    # THEN every action succeeded (MAVSDK retries; the vehicle re-acknowledges repeats without re-executing)
    assert s.actions and all(v == "SUCCESS" for v in s.actions.values()), s.actions
    assert abs(s.hover_mean_err_m) <= 0.05, s.hover_mean_err_m
    assert relay.counts["dropped"] > 100
