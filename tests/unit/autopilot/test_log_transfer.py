"""The log-download protocol, vehicle side, against a client that downloads as MAVSDK's LogFiles plugin does
(GIVEN / WHEN / THEN).

Logs are real files in a temporary PX4-style tree (``YYYY-MM-DD/HH_MM_SS.ulg``) served by DirectoryLogStore; every
message crosses a real MAVLink 2 encode/decode (pymavlink's development dialect)."""
from __future__ import annotations

import os

import numpy as np
import pytest
from pymavlink.dialects.v20 import development as m

from autopilot.mavlink.log_transfer import DATA_LEN, LogTransfer
from autopilot.storage.logstore import DirectoryLogStore

CHUNK = 128 * DATA_LEN  # [bytes] what MAVSDK asks per LOG_REQUEST_DATA
VEHICLE = (1, 1)


class Gcs:
    """A ground station on one link; ``now`` [s] is the shared clock, advanced by ``dt`` per call."""

    def __init__(self, proto: LogTransfer) -> None:
        self.proto = proto
        self.tx = m.MAVLink(None, srcSystem=245, srcComponent=190)
        self.rx = m.MAVLink(None, srcSystem=1, srcComponent=1)
        self.decoder = m.MAVLink(None)
        self.decoder.robust_parsing = True
        self.now = 0.0
        self.most_per_call = 0

    def wire(self, msg, mav):
        out = self.decoder.parse_buffer(msg.pack(mav))
        assert out and len(out) == 1 and out[0].get_type() != "BAD_DATA"
        return out[0]

    def _got(self, out: list) -> list:
        self.most_per_call = max(self.most_per_call, len(out))
        return [self.wire(o, self.rx) for o in out]

    def send(self, msg, dt: float = 0.004) -> list:
        self.now += dt
        return self._got(self.proto.handle(self.wire(msg, self.tx), self.now))

    def tick(self, dt: float = 0.004) -> list:
        self.now += dt
        return self._got(self.proto.tick(self.now))

    def drain(self, first: list, dt: float = 0.004, limit: int = 100_000) -> list:
        """Everything a request streams: its first answer, then ticks until they bring nothing."""
        out = list(first)
        for _ in range(limit):
            more = self.tick(dt)
            if not more and self.proto.state == "idle":
                return out
            out += more
        raise AssertionError("the stream never ended")

    def request_list(self, start: int = 0, end: int = 0xFFFF) -> list:
        return self.drain(self.send(m.MAVLink_log_request_list_message(*VEHICLE, start, end)))

    def request_data(self, log_id: int, ofs: int, count: int) -> list:
        return self.drain(self.send(m.MAVLink_log_request_data_message(*VEHICLE, log_id, ofs, count)))

    def download(self, log_id: int, size: int, dt: float = 0.004) -> bytes:
        """MAVSDK's download: chunks of 128 × 90 bytes in sequence; each LOG_DATA must have an ofs that is a
        multiple of 90 inside the current chunk and is written at that ofs; the next chunk is asked as soon as
        every 90-byte bin of this one is present; done when the bytes written equal LOG_ENTRY.size."""
        buf = bytearray(size)
        for chunk in range((size + CHUNK - 1) // CHUNK):
            start, n = chunk * CHUNK, min(CHUNK, size - chunk * CHUNK)
            bins = [False] * ((n + DATA_LEN - 1) // DATA_LEN)
            out = self.send(m.MAVLink_log_request_data_message(*VEHICLE, log_id, start, n), dt)
            while not all(bins):
                assert out or self.proto.state != "idle", "stream ended with bins missing"
                for d in out:
                    assert d.get_type() == "LOG_DATA" and d.id == log_id and d.count <= DATA_LEN
                    assert d.ofs % DATA_LEN == 0 and start <= d.ofs < start + n, d.ofs
                    buf[d.ofs:d.ofs + d.count] = bytes(d.data[:d.count])
                    bins[(d.ofs - start) // DATA_LEN] = True
                out = self.tick(dt) if not all(bins) else []
        return bytes(buf)


def make_logs(root, sizes: list[int], seed: int = 3) -> list[bytes]:
    """PX4-style logs, one per size, on successive days (created out of order), with mtimes a day apart."""
    rng = np.random.default_rng(seed)
    contents = [rng.integers(0, 256, s, dtype=np.uint8).tobytes() for s in sizes]
    for i in reversed(range(len(sizes))):
        p = root / f"2024-01-{i + 1:02d}" / "10_00_00.ulg"
        p.parent.mkdir(parents=True)
        p.write_bytes(contents[i])
        os.utime(p, (1_704_103_200 + 86400 * i,) * 2)
    return contents


@pytest.fixture
def root(tmp_path):
    return tmp_path / "log"


@pytest.fixture
def gcs(root) -> Gcs:
    root.mkdir()
    return Gcs(LogTransfer(DirectoryLogStore(root)))


# ------------------------------------------------------------------------------------------------- entries
def test_no_logs_is_one_entry_with_num_logs_0(gcs):
    (e,) = gcs.request_list()
    assert e.get_type() == "LOG_ENTRY" and (e.id, e.num_logs, e.size) == (0, 0, 0)


def test_a_missing_log_folder_is_no_logs(tmp_path):
    (e,) = Gcs(LogTransfer(DirectoryLogStore(tmp_path / "none"))).request_list()
    assert (e.id, e.num_logs) == (0, 0)


@pytest.mark.parametrize("sizes", [[1000], [1000, 90 * 300, 77]], ids=["1 log", "3 logs"])
def test_entries_are_0_based_sorted_by_date_with_exact_size_and_mtime(gcs, root, sizes):
    # GIVEN logs on successive days (and a file that is not a log)
    make_logs(root, sizes)
    (root / "notes.txt").write_text("not a log")
    # WHEN the list is asked as MAVSDK does (0 .. 0xFFFF)
    entries = gcs.request_list()
    # THEN one LOG_ENTRY per log, ids 0.., in date order, with the exact size and the mtime
    assert [e.get_type() for e in entries] == ["LOG_ENTRY"] * len(sizes)
    assert [(e.id, e.num_logs, e.last_log_num) for e in entries] == [(i, len(sizes), len(sizes) - 1)
                                                                      for i in range(len(sizes))]
    assert [e.size for e in entries] == sizes
    assert [e.time_utc for e in entries] == [1_704_103_200 + 86400 * i for i in range(len(sizes))]


def test_a_range_of_entries_is_sent_back_to_back_and_clamped(gcs, root):
    make_logs(root, [10, 20, 30])
    # WHEN a missing range is re-asked THEN only it comes; a range past the end is clamped to the last log
    assert [e.id for e in gcs.request_list(1, 1)] == [1]
    assert [(e.id, e.last_log_num) for e in gcs.request_list(1, 9)] == [(1, 2), (2, 2)]
    assert [e.id for e in gcs.request_list(7, 9)] == [2]
    assert gcs.request_list(2, 1) == []  # start > end: nothing


# ------------------------------------------------------------------------------------------------- download
@pytest.mark.parametrize("size", [1, 89, 90, 91, CHUNK, CHUNK + 1, 3 * CHUNK + 1234, 90 * 1000])
def test_a_download_reassembled_from_log_data_equals_the_file(gcs, root, size):
    # GIVEN one log WHEN MAVSDK lists and downloads it
    (content,) = make_logs(root, [size])
    (entry,) = gcs.request_list()
    got = gcs.download(entry.id, entry.size)
    # THEN the bytes equal the file, and no call emitted more than the budget
    assert got == content
    assert gcs.most_per_call <= 20


def test_a_1_mb_log_downloads_well_under_a_minute_at_either_loop_rate(root):
    root.mkdir()
    (content,) = make_logs(root, [1_000_000])
    for dt in (0.004, 0.020):  # [s] a 250 Hz and a 50 Hz loop
        gcs = Gcs(LogTransfer(DirectoryLogStore(root)))
        (entry,) = gcs.request_list()
        t0 = gcs.now
        assert gcs.download(entry.id, entry.size, dt) == content
        # THEN (with zero link latency) it takes about 1e6 / 90 / 1000 s ≈ 11 s
        assert gcs.now - t0 < 20.0, (dt, gcs.now - t0)
        assert gcs.most_per_call <= 20


def test_data_is_clamped_to_the_file_and_a_short_packet_ends_it(gcs, root):
    (content,) = make_logs(root, [1000])
    gcs.request_list()
    # WHEN a range running past the end is asked (MAVSDK re-asks whole bins) THEN it stops at the end
    out = gcs.request_data(0, 900, 2**32 - 1)
    assert [(d.ofs, d.count) for d in out] == [(900, 90), (990, 10)]
    assert bytes(out[1].data[:10]) == content[990:]
    out = gcs.request_data(0, 0, 180)
    assert [(d.ofs, d.count) for d in out] == [(0, 90), (90, 90)]


@pytest.mark.parametrize("ofs,count", [(1000, 90), (5000, 90), (2**32 - 1, 2**32 - 1), (0, 0), (450, 0)])
def test_a_request_at_or_past_the_end_or_of_nothing_gets_one_empty_log_data(gcs, root, ofs, count):
    make_logs(root, [1000])
    gcs.request_list()
    (d,) = gcs.request_data(0, ofs, count)
    assert d.get_type() == "LOG_DATA" and (d.id, d.ofs, d.count) == (0, ofs, 0)


def test_a_log_that_does_not_exist_is_answered_with_nothing(gcs, root):
    make_logs(root, [1000])
    gcs.request_list()
    assert gcs.request_data(1, 0, 90) == [] and gcs.request_data(0xFFFF, 0, 90) == []
    assert gcs.proto.counts["unknown_id"] == 2
    # AND without any list first, a data request lists by itself
    fresh = Gcs(LogTransfer(DirectoryLogStore(root)))
    assert [d.count for d in fresh.request_data(0, 0, 100)] == [90, 10]


def test_a_flood_of_requests_serves_only_the_latest(gcs, root):
    make_logs(root, [CHUNK * 4])
    gcs.request_list()
    # WHEN a thousand data requests arrive back to back
    for i in range(1000):
        gcs.send(m.MAVLink_log_request_data_message(*VEHICLE, 0, (i % 4) * CHUNK, CHUNK), dt=0.0)
    # THEN only the last one streams on, from its own offset
    out = gcs.drain([])
    assert out and {d.ofs // CHUNK for d in out} == {999 % 4}
    assert out[-1].ofs + out[-1].count == 4 * CHUNK


def test_log_request_end_stops_streaming(gcs, root):
    make_logs(root, [CHUNK])
    gcs.request_list()
    assert len(gcs.send(m.MAVLink_log_request_data_message(*VEHICLE, 0, 0, CHUNK))) == 20
    assert gcs.send(m.MAVLink_log_request_end_message(*VEHICLE)) == []
    assert gcs.tick(1.0) == [] and gcs.proto.state == "idle"


def test_a_list_request_replaces_a_data_stream(gcs, root):
    make_logs(root, [CHUNK, 10])
    gcs.request_list()
    gcs.send(m.MAVLink_log_request_data_message(*VEHICLE, 0, 0, CHUNK))
    out = gcs.drain(gcs.send(m.MAVLink_log_request_list_message(*VEHICLE, 0, 0xFFFF)))
    assert [e.get_type() for e in out] == ["LOG_ENTRY", "LOG_ENTRY"]


def test_erase_deletes_every_log(gcs, root):
    # GIVEN three logs (and a file that is not one)
    make_logs(root, [10, 20, 30])
    (root / "keep.txt").write_text("x")
    gcs.request_list()
    # WHEN LOG_ERASE arrives THEN nothing is sent back, the logs and their empty folders are gone
    assert gcs.send(m.MAVLink_log_erase_message(*VEHICLE)) == []
    assert sorted(p.name for p in root.iterdir()) == ["keep.txt"]
    # AND the next list has no logs; data of a former log is answered with nothing
    (e,) = gcs.request_list()
    assert e.num_logs == 0
    assert gcs.request_data(0, 0, 90) == []


def test_requests_to_another_vehicle_are_ignored(root):
    root.mkdir()
    make_logs(root, [10])
    gcs = Gcs(LogTransfer(DirectoryLogStore(root), target=(1, 1)))
    assert gcs.send(m.MAVLink_log_request_list_message(2, 1, 0, 0xFFFF)) == []
    assert gcs.send(m.MAVLink_log_request_list_message(1, 7, 0, 0xFFFF)) == []
    assert len(gcs.send(m.MAVLink_log_request_list_message(1, 1, 0, 0xFFFF))) == 1


def test_the_store_reads_nothing_for_unknown_ids_or_bad_ranges(root):
    root.mkdir()
    (content,) = make_logs(root, [100])
    store = DirectoryLogStore(root)
    assert store.read(0, 0, 10) == b""  # not listed yet
    assert store.entries() == [(0, 100, 1_704_103_200)]
    assert store.read(0, 95, 10) == content[95:] and store.read(1, 0, 10) == b"" and store.read(0, -1, 5) == b""


class CountingStore(DirectoryLogStore):
    scans = 0

    def entries(self) -> list[tuple[int, int, int]]:
        self.scans += 1
        return super().entries()


def test_a_flood_of_list_requests_scans_the_store_once_a_second(root):
    # GIVEN a vehicle with logs
    root.mkdir()
    make_logs(root, [10, 20])
    store = CountingStore(root)
    gcs = Gcs(LogTransfer(store))
    # WHEN 500 list requests (and END requests) arrive within 2 s
    for i in range(500):
        kind = m.MAVLink_log_request_end_message if i % 2 else m.MAVLink_log_request_list_message
        gcs.send(kind(*VEHICLE) if i % 2 else kind(*VEHICLE, 0, 0xFFFF), dt=0.004)
    # THEN the store was scanned about once a second, not 250 times
    assert store.scans <= 3
    # AND a log written meanwhile shows up once a second has passed
    (root / "2024-02-01").mkdir()
    (root / "2024-02-01" / "08_00_00.ulg").write_bytes(b"new")
    gcs.now += 1.0
    assert [e.size for e in gcs.request_list()] == [10, 20, 3]
