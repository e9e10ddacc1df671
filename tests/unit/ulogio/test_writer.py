"""The ULog writer (ulogio.writer) read back with pyulog: exact values, definitions, a killed writer, a full
queue and a full disk (GIVEN / WHEN / THEN)."""
from __future__ import annotations

import errno
import os
import random
import signal
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from pyulog import ULog

import ulogio.writer as writer_module
from tests.unit.ulogio.ulog_walk import walk
from ulogio.format import Topic
from ulogio.writer import ULogWriter

ROOT = Path(__file__).resolve().parents[3]
ALL = Topic("all_types", ["uint64_t timestamp", "int8_t i8", "uint8_t u8", "int16_t i16", "uint16_t u16",
                          "int32_t i32", "uint32_t u32", "int64_t i64", "uint64_t u64", "float f", "double d",
                          "bool b", "float[4] q", "char[10] name"])
SMALL = Topic("small", ["uint64_t timestamp", "float x", "int32_t n"])
UNUSED = Topic("unused", ["uint64_t timestamp", "float y"])


def wait_for(predicate, timeout_s: float = 5.0) -> bool:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if predicate():
            return True
        time.sleep(0.005)
    return predicate()


def chars(data, field: str, n: int) -> str:
    return bytes(int(data[f"{field}[{i}]"][0]) & 0xFF for i in range(n)).rstrip(b"\0").decode()


def test_pyulog_reads_back_every_value_info_parameter_and_message(tmp_path):
    # GIVEN a writer with info entries, int and float parameters and three topics
    path = tmp_path / "a.ulg"
    info = {"sys_name": "trirotor-sitl", "uint32_t ver_sw_release": 0x00010000, "int32_t time_ref_utc": 0,
            "ver_hw": "SITL"}
    w = ULogWriter(path, [ALL, SMALL, UNUSED], info, {"MAV_SYS_ID": 1, "ATT_ZETA": 0.75}, start_us=1_000)
    # WHEN records at the extremes of each type, a text, a parameter change and more records are written
    extremes = (-128, 255, -32768, 65535, -2 ** 31, 2 ** 32 - 1, -2 ** 63, 2 ** 64 - 1, 0.1, 0.1, True,
                (1.0, -0.5, 0.25, 3.0e-8), "tri")
    w.write(ALL, 2_000, extremes)
    w.write_many([(SMALL, 2_500, (1.5, -7)), (SMALL, 3_000, {"x": 2.5})])
    w.log_text(4, 3_100, "low battery")
    w.param_changed("MAV_SYS_ID", 2.0, 3_200)  # a float value for an int32_t parameter stays int32_t
    w.param_changed("ATT_ZETA", 0.5, 3_300)
    w.write(SMALL, 4_000, (3.5, 9))
    w.close()
    u = ULog(str(path))
    a = u.get_dataset("all_types").data
    s = u.get_dataset("small").data
    # THEN every field holds exactly what was written (floats as float32, doubles in full)
    ints = ("i8", "u8", "i16", "u16", "i32", "u32", "i64", "u64")
    assert [int(a[k][0]) for k in ints] == list(extremes[:8])
    assert a["f"][0] == np.float32(0.1) and a["d"][0] == 0.1 and a["b"][0] == 1
    assert [a[f"q[{i}]"][0] for i in range(4)] == [np.float32(v) for v in extremes[11]]
    assert chars(a, "name", 10) == "tri" and list(a["timestamp"]) == [2_000]
    assert list(s["timestamp"]) == [2_500, 3_000, 4_000] and list(s["x"]) == [1.5, 2.5, 3.5]
    assert list(s["n"]) == [-7, 0, 9]  # the mapping's missing int defaults to 0
    # AND the info, the initial parameters and their changes are there with their types
    assert u.msg_info_dict == {"sys_name": "trirotor-sitl", "ver_sw_release": 0x00010000, "time_ref_utc": 0,
                               "ver_hw": "SITL"}
    assert u.initial_parameters == {"MAV_SYS_ID": 1, "ATT_ZETA": 0.75}
    assert u.changed_parameters == [(3_000, "MAV_SYS_ID", 2), (3_000, "ATT_ZETA", 0.5)]
    assert isinstance(u.changed_parameters[0][2], int)
    # AND the logged string keeps its level and time
    assert [(m.log_level_str(), m.timestamp, m.message) for m in u.logged_messages] == [
        ("WARNING", 3_100, "low battery")]
    # AND a declared but unused topic has its format and no subscription
    assert "unused" in u.message_formats and "unused" not in {d.name for d in u.data_list}
    assert (w.written, w.dropped, w.rejected, w.error) == (4, 0, 0, None) and not u.file_corruption


def test_subscriptions_come_lazily_before_each_topics_first_data_with_ids_from_zero(tmp_path):
    # GIVEN two topics written in the order SMALL, ALL
    path = tmp_path / "ids.ulg"
    with ULogWriter(path, [ALL, SMALL], start_us=0) as w:
        w.write(SMALL, 10, (1.0, 1))
        w.write(ALL, 20, {"name": "x"})
        w.write(SMALL, 30, (2.0, 2))
    msgs = walk(path.read_bytes())
    # THEN the definitions come first, then A(0, small) before its D, A(1, all_types) before its D
    types = "".join(m.type for m in msgs)
    assert types.startswith("BFF") and types.replace("S", "") == "BFFADADD"
    subs = [(m.payload[0], int.from_bytes(m.payload[1:3], "little"), m.payload[3:].decode())
            for m in msgs if m.type == "A"]
    assert subs == [(0, 0, "small"), (0, 1, "all_types")]
    assert [int.from_bytes(m.payload[:2], "little") for m in msgs if m.type == "D"] == [0, 1, 0]


def _write_sample_file(path: Path, n: int = 300) -> None:
    with ULogWriter(path, [SMALL], {"sys_name": "cut"}, {"P_A": 1}, start_us=0) as w:
        for i in range(n):
            w.write(SMALL, 1_000 * (i + 1), (0.5 * i, i))
            if i % 50 == 0:
                w.log_text(6, 1_000 * (i + 1), f"at {i}")


def test_a_file_cut_at_any_byte_reads_up_to_its_last_complete_message(tmp_path):
    # GIVEN a complete file and the positions of its messages
    full_path = tmp_path / "full.ulg"
    _write_sample_file(full_path)
    data = full_path.read_bytes()
    msgs = walk(data)
    data_start = next(m.start for m in msgs if m.type == "A")
    edges = [m.end for m in msgs[-20:]] + [m.end - 1 for m in msgs[-20:]] + [data_start, len(data)]
    cuts = sorted(set(random.Random(7).sample(range(data_start, len(data)), 150) + edges))
    for cut in cuts:
        # WHEN only the first `cut` bytes survive (a kill between two writes, or during one)
        part = tmp_path / "part.ulg"
        part.write_bytes(data[:cut])
        u = ULog(str(part))
        # THEN pyulog reads exactly the records whose messages are complete
        complete = sum(1 for m in msgs if m.type == "D" and m.end <= cut)
        got = u.get_dataset("small").data if complete else {"timestamp": [], "n": []}
        assert list(got["timestamp"]) == [1_000 * (i + 1) for i in range(complete)], cut
        assert list(got["n"]) == list(range(complete)), cut
        assert len(u.logged_messages) == sum(1 for m in msgs if m.type == "L" and m.end <= cut)


def test_a_file_cut_inside_the_definitions_still_opens(tmp_path):
    # GIVEN a file cut after the header, somewhere in its definitions
    full_path = tmp_path / "full.ulg"
    _write_sample_file(full_path, 5)
    data = full_path.read_bytes()
    for cut in range(16, next(m.start for m in walk(data) if m.type == "A"), 7):
        part = tmp_path / "part.ulg"
        part.write_bytes(data[:cut])
        # WHEN pyulog reads it THEN it does not raise and finds no data
        assert ULog(str(part)).data_list == []


CHILD = textwrap.dedent("""
    import sys, time
    from ulogio.format import Topic
    from ulogio.writer import ULogWriter
    t = Topic("small", ["uint64_t timestamp", "float x", "int32_t n"])
    w = ULogWriter(sys.argv[1], [t], {"sys_name": "victim"}, {}, start_us=0, flush_interval_s=0.02,
                   sync_interval_s=0.02)
    i = 0
    while True:
        w.write(t, 1000 * (i + 1), (0.5 * i, i))
        i += 1
        if i % 20 == 0:
            time.sleep(0.001)
""")


@pytest.mark.timeout(60)
def test_a_writer_killed_with_sigkill_leaves_a_readable_file(tmp_path):
    # GIVEN a child process that writes records as fast as it can, flushing every 20 ms (a sync every 20 ms of
    # log time: every 20 records)
    path = tmp_path / "killed.ulg"
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    child = subprocess.Popen([sys.executable, "-c", CHILD, str(path)], cwd=ROOT, env=env)
    try:
        # WHEN it has flushed a few times and is killed with SIGKILL mid-stream
        assert wait_for(lambda: path.exists() and path.stat().st_size > 20_000, 30.0)
        time.sleep(0.05)
        os.kill(child.pid, signal.SIGKILL)
        child.wait(10)
    finally:
        if child.poll() is None:
            child.kill()
            child.wait(10)
    data = path.read_bytes()
    u = ULog(str(path))
    d = u.get_dataset("small").data
    n = len(d["timestamp"])
    # THEN every complete record is there, in order, with its values, and nothing else
    assert n == sum(1 for m in walk(data) if m.type == "D") and n > 500
    assert np.array_equal(d["timestamp"], 1000 * (np.arange(n) + 1))
    assert np.array_equal(d["n"], np.arange(n))
    assert np.array_equal(d["x"], (0.5 * np.arange(n)).astype(np.float32))
    # AND the definitions and the sync messages made it too
    assert sum(1 for m in walk(data) if m.type == "S") >= 1 and u.msg_info_dict["sys_name"] == "victim"


def test_a_full_queue_counts_drops_and_the_file_gets_a_dropout(tmp_path, monkeypatch):
    # GIVEN a writer with room for 4 queued records whose thread is stalled inside its first record
    entered, release = threading.Event(), threading.Event()
    original = ULogWriter._encode

    def stalled(self, item, buf):
        entered.set()
        release.wait(10)
        original(self, item, buf)

    monkeypatch.setattr(ULogWriter, "_encode", stalled)
    path = tmp_path / "drop.ulg"
    w = ULogWriter(path, [SMALL], start_us=0, queue_size=4)
    assert w.write(SMALL, 1_000, (1.0, 1)) and entered.wait(5)
    # WHEN 4 more records fill the queue and 10 more find it full
    assert all(w.write(SMALL, 1_000 * i, (float(i), i)) for i in range(2, 6))
    assert not any(w.write(SMALL, 1_000 * i, (float(i), i)) for i in range(6, 16))
    # THEN the 10 are counted as dropped and the caller was never blocked
    assert w.dropped == 10
    # WHEN the thread catches up and the next record is written
    release.set()
    assert wait_for(lambda: w.queued == 0)
    assert w.write(SMALL, 16_000, (16.0, 16))
    w.close()
    u = ULog(str(path))
    # THEN the file holds the kept records and one dropout as long as the gap (6 ms … 16 ms)
    assert list(u.get_dataset("small").data["n"]) == [1, 2, 3, 4, 5, 16]
    assert [o.duration for o in u.dropouts] == [10] and (w.written, w.dropped) == (6, 10)


def test_a_disk_full_at_open_leaves_an_inert_writer_with_the_reason(tmp_path):
    # GIVEN a path whose writes fail with ENOSPC (/dev/full), or one that cannot be created
    if not os.path.exists("/dev/full"):
        pytest.skip("no /dev/full")
    for path in ("/dev/full", tmp_path / "no" / "such" / "dir.ulg"):
        # WHEN a writer opens it and is given records
        w = ULogWriter(path, [SMALL], start_us=0)
        # THEN nothing raises; the writes are refused and the error says why
        assert w.write(SMALL, 1, (1.0, 1)) is False
        w.close()
        assert w.error is not None and w.written == 0
    w = ULogWriter("/dev/full", [SMALL])
    assert "No space left" in w.error
    w.close()


class FillingFile:
    """A real file on a disk with ``budget`` bytes left: the write that crosses it fails with ENOSPC."""

    def __init__(self, path, budget: int) -> None:
        self._f = open(path, "wb", buffering=0)
        self.budget = budget

    def write(self, data) -> int:
        room = self.budget
        if len(data) > room:
            if room:
                self._f.write(bytes(data[:room]))
                self.budget = 0
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        self.budget -= len(data)
        return self._f.write(data)

    def fileno(self) -> int:
        return self._f.fileno()

    def close(self) -> None:
        self._f.close()


def test_a_disk_filling_up_mid_flight_stops_the_log_and_never_raises_into_the_caller(tmp_path, monkeypatch):
    # GIVEN a writer on a disk with 3000 bytes left, flushing every 10 ms
    monkeypatch.setattr(writer_module, "open", lambda p, *a, **k: FillingFile(p, 3000), raising=False)
    path = tmp_path / "full.ulg"
    w = ULogWriter(path, [SMALL], {"sys_name": "full"}, start_us=0, flush_interval_s=0.01)
    # WHEN the caller keeps writing well past that
    results = []
    for i in range(2000):
        results.append(w.write(SMALL, 1_000 * (i + 1), (float(i), i)))
        if i % 100 == 0:
            time.sleep(0.02)
    # THEN the writer reports the full disk and refuses further records, without an exception
    assert wait_for(lambda: w.error is not None)
    assert "No space left" in w.error and w.write(SMALL, 10**9, (0.0, 0)) is False
    w.close()
    # AND the file holds the records that fitted, readable up to the cut
    d = ULog(str(path)).get_dataset("small").data
    assert path.stat().st_size == 3000 and 0 < len(d["n"]) < 2000
    assert list(d["n"]) == list(range(len(d["n"])))
    assert results[0] is True


def test_records_that_do_not_fit_their_topic_are_rejected_and_the_rest_is_written(tmp_path):
    # GIVEN a writer
    path = tmp_path / "bad.ulg"
    with ULogWriter(path, [SMALL], start_us=0) as w:
        # WHEN a record carries a string for a float, one has too few values, one names an unknown topic,
        # a batch holds malformed items, a timestamp is no number and a batch holds no record at all
        w.write(SMALL, 1, (1.0, 1))
        w.write(SMALL, 2, ("one", 2))
        w.write(SMALL, 3, (3.0,))
        w.write(UNUSED, 4, (4.0,))
        w.write_many([(SMALL, 5, (5.0, 5)), "not a record", (SMALL, 6), (SMALL, 7, (7.0, 7))])
        w.write(SMALL, "late", (8.0, 8))  # type: ignore[arg-type]
        w.write_many([None])  # type: ignore[list-item]
    # THEN they are counted, not raised, and the good ones are in the file
    assert (w.rejected, w.written, w.error) == (7, 3, None)
    assert list(ULog(str(path)).get_dataset("small").data["n"]) == [1, 5, 7]


def test_the_file_is_flushed_while_open_with_sync_messages_and_close_is_idempotent(tmp_path):
    # GIVEN a writer flushing every 20 ms with a sync every 20 ms of log time
    path = tmp_path / "live.ulg"
    w = ULogWriter(path, [SMALL], start_us=0, flush_interval_s=0.02, sync_interval_s=0.02)
    # WHEN records stamped 10 ms apart arrive over 0.2 s
    for i in range(20):
        w.write(SMALL, 10_000 * (i + 1), (float(i), i))
        time.sleep(0.01)
    # THEN the file on disk already holds them before close
    assert wait_for(lambda: sum(1 for m in walk(path.read_bytes()) if m.type == "D") == 20)
    assert sum(1 for m in walk(path.read_bytes()) if m.type == "S") >= 2
    # AND close twice is harmless, and a write after close is refused
    w.close()
    w.close()
    assert w.write(SMALL, 99_000, (0.0, 0)) is False and w.written == 20


def _write_run(path, thread_pace_s: float) -> bytes:
    """The same records in one file, the writer's thread slowed by thread_pace_s [s] between queue items."""
    w = ULogWriter(path, [SMALL], start_us=0, flush_interval_s=0.005, sync_interval_s=0.01)
    for i in range(300):
        w.write(SMALL, 1_000 * (i + 1), (float(i), i))
        if thread_pace_s:
            time.sleep(thread_pace_s)
    w.close()
    return path.read_bytes()


def test_identical_records_give_identical_bytes_whatever_the_threads_timing(tmp_path):
    # GIVEN the same 300 records (0.3 s of log time), once queued at once and once trickled over ~0.6 s
    fast, slow = _write_run(tmp_path / "fast.ulg", 0.0), _write_run(tmp_path / "slow.ulg", 0.002)
    # THEN the files are byte for byte the same, with a sync every 10 ms of log time
    assert fast == slow
    assert sum(1 for m in walk(fast) if m.type == "S") == 29
