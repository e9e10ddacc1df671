"""Hostile input while the vehicle hovers: 100,000 malformed datagrams of the docs/mavlink.md §9 classes at
the GCS link and the simulator link, valid commands interleaved; then a flood of valid traffic
(GIVEN / WHEN / THEN)."""
from __future__ import annotations

import json
import socket
import threading
import time
from collections import Counter

import pytest
from pymavlink.dialects.v20 import common as m

from tests.sitl.fuzz import Fuzzer
from tests.sitl.gcs_client import PymavlinkGcs
from trirotor_sitl.logs import read_csv

pytestmark = [pytest.mark.sitl, pytest.mark.slow]
N_PER_LINK = 50_000


def _sim_time_rate(gcs: PymavlinkGcs, seconds: float) -> float:
    """Simulated seconds per wall second, from ATTITUDE.time_boot_ms (the loop's clock) over a wall window."""
    first = gcs.wait(lambda x: x.get_type() == "ATTITUDE", 2.0)
    t0 = time.monotonic()
    last = first
    end = t0 + seconds
    while time.monotonic() < end:
        for x in gcs.recv(0.05):
            if x.get_type() == "ATTITUDE":
                last = x
    return (last.time_boot_ms - first.time_boot_ms) / 1000.0 / (time.monotonic() - t0)


def test_fuzz_and_flood_while_hovering(sitl_factory):
    # GIVEN a hovering vehicle (real time, lockstep) and a GCS connection
    sitl = sitl_factory("--auto-takeoff", "1.0")
    gcs = PymavlinkGcs(sitl.gcs_port)
    try:
        assert gcs.wait(lambda x: x.get_type() == "STATUSTEXT" and "takeoff complete" in x.text, 30.0) is not None
        nominal = _sim_time_rate(gcs, 2.0)
        # WHEN 50,000 malformed datagrams go to each link (the GCS socket and the HIL port), with one valid
        # command interleaved every 100 on the GCS link
        hil = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        kinds: Counter[str] = Counter()
        done = threading.Event()

        def fuzz_hil() -> None:
            f = Fuzzer(2)
            for k in range(N_PER_LINK):
                kind, data = f.next()
                hil.sendto(data, ("127.0.0.1", sitl.hil_port))
                kinds["hil_" + kind] += 1
                if k % 50 == 0:
                    time.sleep(0.01)
            done.set()

        th = threading.Thread(target=fuzz_hil)
        th.start()
        f = Fuzzer(1)
        sent_cmds, t0 = 0, time.monotonic()
        acks = 0
        for k in range(N_PER_LINK):
            kind, data = f.next()
            gcs.send_raw(data)
            kinds[kind] += 1
            if k % 100 == 0:
                gcs.send(m.MAVLink_command_long_message(1, 1, m.MAV_CMD_REQUEST_MESSAGE, 0,
                                                        m.MAVLINK_MSG_ID_AUTOPILOT_VERSION, 0, 0, 0, 0, 0, 0))
                sent_cmds += 1
            if k % 50 == 0:
                acks += sum(1 for x in gcs.recv(0.01) if x.get_type() == "COMMAND_ACK")
        th.join()
        fuzz_s = time.monotonic() - t0
        acks += sum(1 for x in gcs.recv(1.0) if x.get_type() == "COMMAND_ACK")
        rate_after = _sim_time_rate(gcs, 2.0)
        # AND a flood of valid traffic at 10x the normal rate (PARAM_REQUEST_READ + HEARTBEAT, ~1000 msg/s, 5 s)
        flood_start = time.monotonic()
        n_flood = 0
        while time.monotonic() - flood_start < 5.0:
            for _ in range(20):
                gcs.send(m.MAVLink_param_request_read_message(1, 1, b"", n_flood % 40))
                n_flood += 1
            gcs.heartbeat()
            gcs.recv(0.02)
        flood_rate = _sim_time_rate(gcs, 2.0)
        alive = sitl.proc.poll() is None
    finally:
        gcs.close()
        code = sitl.stop()
    stats = json.loads((sitl.log_dir / "autopilot_stats.json").read_text())
    truth, _ = read_csv(sitl.log_dir / "truth.csv")
    # THEN nothing crashed, no parser raised, every class was sent
    assert alive and code == 0
    assert stats["parser_exceptions"] == 0 and stats["counts"].get("handler_errors", 0) == 0
    assert sum(kinds.values()) >= 100_000 and len([k for k in kinds if not k.startswith("hil_")]) == 9
    # AND valid commands interleaved with the garbage were still acknowledged (>= 99 %)
    assert acks >= 0.99 * sent_cmds, (acks, sent_cmds)
    # AND the loop kept its rate within 5 % during fuzz and flood (sim time per wall time, lockstep at speed 1)
    assert abs(rate_after / nominal - 1.0) <= 0.05 and abs(flood_rate / nominal - 1.0) <= 0.05, (nominal, rate_after,
                                                                                                    flood_rate)
    # AND the vehicle kept hovering: true altitude within 0.1 m of 1 m throughout, never crashed
    fly = (truth["time_us"] > truth["time_us"][-1] - (fuzz_s + 9.0) * 1e6) & (truth["time_us"] < truth["time_us"][-1] - 0.5e6)
    assert abs(-truth["pos_d"][fly] - 1.0).max() <= 0.1 and not truth["crashed"].astype(int).any()
    print(f"fuzz: {sum(kinds.values())} datagrams in {fuzz_s:.1f} s, {acks}/{sent_cmds} commands acked, "
          f"rate {nominal:.3f} -> {rate_after:.3f} (flood {flood_rate:.3f}), counts {stats['gcs']}")
