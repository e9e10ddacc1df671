"""MAVLink 2 signing: unsigned, wrong key, replay, cross-link replay, far-future forgery, MAVLink 1 downgrade."""
from __future__ import annotations

import socket

import pytest
from pymavlink.dialects.v20 import common as m

from autopilot.mavlink.signing import SignatureVerifier, setup_outgoing, signing_time

KEY = bytes(range(32))
NOW = signing_time(1_800_000_000.0)


def _parse(buf: bytes):
    p = m.MAVLink(None)
    p.robust_parsing = True
    return p.parse_buffer(buf)[0]


def _gcs(key: bytes | None, ts: int = NOW, link_id: int = 0) -> m.MAVLink:
    mav = m.MAVLink(None, srcSystem=255, srcComponent=190)
    if key is not None:
        setup_outgoing(mav, key, link_id, ts)
    return mav


def _arm(mav, mavlink1: bool = False) -> bytes:
    return m.MAVLink_command_long_message(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0).pack(mav, force_mavlink1=mavlink1)


def test_signed_with_the_key_is_accepted_once_and_replays_are_dropped():
    v = SignatureVerifier(KEY)
    frame = _arm(_gcs(KEY))
    assert v.accept(_parse(frame), NOW)
    assert not v.accept(_parse(frame), NOW) and v.rejected["replay"] == 1
    # the next packet of the same stream (timestamp + 1) is fine
    g = _gcs(KEY, ts=NOW + 5)
    assert v.accept(_parse(_arm(g)), NOW)


@pytest.mark.parametrize("make,reason", [
    (lambda: _arm(_gcs(None)), "unsigned"),
    (lambda: _arm(_gcs(bytes(32))), "bad_signature"),
    (lambda: _arm(_gcs(None), mavlink1=True), "mavlink1"),
    (lambda: _arm(_gcs(KEY, ts=NOW - 120 * 100_000)), "stale"),  # a new stream two minutes in the past
])
def test_refused_packets(make, reason):
    v = SignatureVerifier(KEY)
    assert not v.accept(_parse(make()), NOW) and v.rejected[reason] == 1


def test_radio_status_may_come_unsigned():
    v = SignatureVerifier(KEY)
    rs = m.MAVLink_radio_status_message(200, 190, 0, 0, 0, 0, 0).pack(_gcs(None))
    assert v.accept(_parse(rs), NOW)


def test_cross_link_replay_is_a_replay():
    # GIVEN one verifier shared by the GCS and the API link WHEN a packet seen on one is replayed on the other
    shared = SignatureVerifier(KEY)
    frame = _arm(_gcs(KEY, link_id=3))
    assert shared.accept(_parse(frame), NOW)  # link A
    # THEN it is refused on link B
    assert not shared.accept(_parse(frame), NOW) and shared.rejected["replay"] == 1


def test_a_forged_far_future_timestamp_does_not_lock_out_the_real_gcs():
    # GIVEN an attacker without the key sending one packet stamped 2^48 - 2 from the GCS's ids and link id
    v = SignatureVerifier(KEY)
    forged = _arm(_gcs(bytes([7]) * 32, ts=2 ** 48 - 2))
    assert not v.accept(_parse(forged), NOW) and v.rejected["bad_signature"] == 1
    # WHEN the real ground station goes on THEN its packets are still accepted
    real = _gcs(KEY)
    assert all(v.accept(_parse(_arm(real)), NOW) for _ in range(5))


def test_the_autopilot_refuses_unsigned_commands_on_a_signed_link(tmp_path):
    # GIVEN an autopilot whose GCS link requires signing (the key from a file)
    from autopilot.app.process import Autopilot
    from autopilot.app.cli import build_parser
    (tmp_path / "key").write_text(KEY.hex())
    gcs_sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    gcs_sock.bind(("127.0.0.1", 0))  # a free port
    port = gcs_sock.getsockname()[1]
    gcs_sock.settimeout(0.3)
    ap = Autopilot(build_parser().parse_args(["--sim", "udpin:127.0.0.1:0", "--gcs",
                                              f"udpout:127.0.0.1:{port}", "--signing-key-file", str(tmp_path / "key")]))
    try:
        ap.service_gcs()
        import time
        time.sleep(0.05)
        ap.service_gcs()  # a HEARTBEAT goes out, signed
        data, addr = gcs_sock.recvfrom(65535)
        assert data[0] == 0xFD and data[2] & 0x01  # the vehicle signs what it sends
        now = signing_time(time.time())
        unsigned = m.MAVLink_command_long_message(1, 1, 31999, 0, 0, 0, 0, 0, 0, 0, 0).pack(_gcs(None))
        signed = m.MAVLink_command_long_message(1, 1, 31999, 0, 0, 0, 0, 0, 0, 0, 0).pack(_gcs(KEY, ts=now))
        gcs_sock.sendto(unsigned, addr)
        gcs_sock.sendto(signed, addr)
        for _ in range(5):
            ap.poll(0.05)
        acks = []
        try:
            while True:
                d, _ = gcs_sock.recvfrom(65535)
                p = m.MAVLink(None)
                acks += [x for x in (p.parse_buffer(d) or []) if x.get_type() == "COMMAND_ACK"]
        except socket.timeout:
            pass
        # THEN only the signed command is answered, and the unsigned one is counted
        assert len(acks) == 1 and ap.verifier.rejected["unsigned"] == 1
    finally:
        ap.close()
        gcs_sock.close()
