"""MAVLink FTP, vehicle side, against a client that behaves like MAVSDK's (GIVEN / WHEN / THEN).

The server serves a real temporary directory through RootedFileStore; every request and reply crosses a real
MAVLink 2 encode/decode (pymavlink's development dialect). Outside the served root sits a secret file that no
request may ever read."""
from __future__ import annotations

import itertools
import os
import zlib

import numpy as np
import pytest
from pymavlink.dialects.v20 import development as m

from autopilot.mavlink.ftp import BURST_BYTES, MAX_DATA, Err, FtpError, FtpServer, Op, Payload, crc32_mavlink
from autopilot.storage.ftproot import RootedFileStore

SECRET = b"TOP SECRET: outside the FTP root"


def reference_crc32(data: bytes) -> int:
    """The MAVLink CRC-32 bit by bit (devguide guide/crc.md): reflected 0xEDB88320, start 0, no final XOR."""
    crc = 0
    for byte in data:
        crc ^= byte
        for _ in range(8):
            crc = (crc >> 1) ^ (0xEDB88320 if crc & 1 else 0)
    return crc


class Client:
    """One FTP client (sysid, compid) as MAVSDK drives it: paths NUL-terminated, a new seq per request."""

    def __init__(self, server: FtpServer, sysid: int = 245, compid: int = 190) -> None:
        self.server, self.sysid, self.compid = server, sysid, compid
        self.tx = m.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        self.rx = m.MAVLink(None, srcSystem=1, srcComponent=1)
        self.decoder = m.MAVLink(None)
        self.decoder.robust_parsing = True
        self.seq, self.now = 0, 0.0
        self.raw: list[bytes] = []  # every reply payload received

    def _wire(self, msg, mav):
        out = self.decoder.parse_buffer(msg.pack(mav))
        assert out and len(out) == 1 and out[0].get_type() != "BAD_DATA"
        return out[0]

    def replies(self, msgs: list) -> list[Payload]:
        got = []
        for msg in msgs:
            w = self._wire(msg, self.rx)
            assert (w.target_system, w.target_component) == (self.sysid, self.compid), "reply not to the sender"
            self.raw.append(bytes(w.payload))
            got.append(Payload.decode(bytes(w.payload)))
        return got

    def send(self, opcode: int, data: bytes = b"", session: int = 0, offset: int = 0, size: int | None = None,
             seq: int | None = None, target: tuple[int, int] = (1, 1)) -> list[Payload]:
        p = Payload(self.seq if seq is None else seq, session, opcode, len(data) if size is None else size, 0, 0,
                    offset, data)
        if seq is None:
            self.seq += 1
        msg = m.MAVLink_file_transfer_protocol_message(0, *target, p.encode())
        self.now += 0.01
        return self.replies(self.server.handle(self._wire(msg, self.tx), self.now))

    def one(self, *args, **kw) -> Payload:
        out = self.send(*args, **kw)
        assert len(out) == 1, out
        assert out[0].seq == (self.seq if kw.get("seq") is None else kw["seq"] + 1) & 0xFFFF, "seq is request + 1"
        return out[0]

    def tick(self, dt: float = 0.02) -> list[Payload]:
        self.now += dt
        return self.replies(self.server.tick(self.now))

    # whole operations, the way MAVSDK's client does them
    def open(self, path: str) -> tuple[int, int]:
        r = self.one(Op.OPEN_FILE_RO, path.encode() + b"\0")
        assert r.opcode == Op.ACK and r.req_opcode == Op.OPEN_FILE_RO and r.size == 4, nak(r)
        return r.session, int.from_bytes(r.data, "little")

    def read_file(self, path: str) -> bytes:
        session, size = self.open(path)
        out = bytearray()
        while len(out) < size:
            r = self.one(Op.READ_FILE, session=session, offset=len(out), size=min(MAX_DATA, size - len(out)))
            assert r.opcode == Op.ACK and r.size > 0, nak(r)
            out += r.data
        assert self.one(Op.TERMINATE_SESSION, session=session).opcode == Op.ACK
        return bytes(out)

    def burst_file(self, path: str) -> bytes:
        session, size = self.open(path)
        out, packets = bytearray(), self.send(Op.BURST_READ_FILE, session=session, size=MAX_DATA)
        for _ in range(10_000):
            if not packets:
                packets = self.tick()
                continue
            p = packets.pop(0)
            assert p.opcode == Op.ACK and p.req_opcode == Op.BURST_READ_FILE and p.offset == len(out), nak(p)
            out += p.data
            if len(out) >= size:
                break
            if p.burst_complete:  # this burst is over, the file is not: ask for the next one
                assert not packets
                packets = self.send(Op.BURST_READ_FILE, session=session, offset=len(out), size=MAX_DATA)
        assert self.one(Op.TERMINATE_SESSION, session=session).opcode == Op.ACK
        return bytes(out)

    def list_dir(self, path: str) -> list[bytes]:
        entries: list[bytes] = []
        for _ in range(1000):
            r = self.one(Op.LIST_DIRECTORY, path.encode() + b"\0", offset=len(entries))
            if r.opcode == Op.NAK:
                assert r.data[0] == Err.EOF, nak(r)
                return entries
            assert r.size > 0 and r.data.endswith(b"\0")
            entries += r.data[:-1].split(b"\0")
        raise AssertionError("listing never ended")


def nak(p: Payload) -> str:
    return f"NAK {Err(p.data[0]).name}" if p.opcode == Op.NAK else f"opcode {p.opcode}"


def error_of(p: Payload) -> Err:
    assert p.opcode == Op.NAK and p.size in (1, 2), p
    return Err(p.data[0])


@pytest.fixture
def tree(tmp_path):
    """GIVEN a served root with files, a subdirectory, logs, a writable storage folder and two symlinks out."""
    root = tmp_path / "root"
    (root / "sub").mkdir(parents=True)
    (root / "log" / "2024-01-01").mkdir(parents=True)
    (root / "storage").mkdir()
    (root / "hello.txt").write_bytes(b"hello world")
    (root / "data.bin").write_bytes(np.random.default_rng(7).integers(0, 256, 100_000, dtype=np.uint8).tobytes())
    (root / "sub" / "inner.txt").write_bytes(b"inner")
    (root / "log" / "2024-01-01" / "12_00_00.ulg").write_bytes(b"ULog" * 10)
    (tmp_path / "secret.txt").write_bytes(SECRET)
    (tmp_path / "outside").mkdir()
    (tmp_path / "outside" / "secret.txt").write_bytes(SECRET)
    os.symlink(tmp_path / "secret.txt", root / "out_link")
    os.symlink(tmp_path / "outside", root / "dir_link")
    os.symlink(root / "hello.txt", root / "in_link")
    return root


@pytest.fixture
def server(tree) -> FtpServer:
    return FtpServer(RootedFileStore(tree, writable="storage"))


@pytest.fixture
def gcs(server) -> Client:
    return Client(server)


# ------------------------------------------------------------------------------------------------- reading
def test_listing_the_root_gives_skip_entries_then_dirs_and_files_and_hides_links_out(gcs):
    # WHEN the root is listed the way MAVSDK does (entry index by entry index until EOF)
    entries = gcs.list_dir("/")
    # THEN '.' and '..' come first as S (PX4), then every entry sorted by name, files with their size
    assert entries == [b"S", b"S", b"Fdata.bin\t100000", b"Fhello.txt\t11", b"Fin_link\t11", b"Dlog",
                       b"Dstorage", b"Dsub"]
    # AND the symlinks pointing out of the root are not listed at all


def test_list_directory_with_time_adds_size_and_mtime_to_every_entry(gcs, tree):
    # GIVEN known modification times
    os.utime(tree / "hello.txt", (1_700_000_000, 1_700_000_000))
    os.utime(tree / "sub", (1_700_000_100, 1_700_000_100))
    # WHEN listed with ListDirectoryWithTime (16, which MAVSDK 4 tries before ListDirectory)
    r = gcs.one(Op.LIST_DIRECTORY_WITH_TIME, b"/\0")
    entries = r.data[:-1].split(b"\0")
    # THEN each entry is <type><name>\t<size>\t<mtime>, directories with size 0 (PX4)
    assert r.opcode == Op.ACK and entries[:2] == [b"S", b"S"]
    assert b"Fhello.txt\t11\t1700000000" in entries and b"Dsub\t0\t1700000100" in entries


def test_a_listing_resumes_at_the_entry_index_and_ends_with_eof(gcs):
    # WHEN listing from entry 6 THEN it starts there; past the last entry THEN NAK EOF
    assert gcs.one(Op.LIST_DIRECTORY, b"/", offset=6).data == b"Dstorage\0Dsub\0"
    assert error_of(gcs.one(Op.LIST_DIRECTORY, b"/", offset=8)) == Err.EOF
    assert error_of(gcs.one(Op.LIST_DIRECTORY, b"nope")) == Err.FILE_NOT_FOUND


def test_a_file_read_by_read_file_and_by_burst_is_identical_to_the_file(gcs, tree):
    expected = (tree / "data.bin").read_bytes()
    # WHEN read with ReadFile AND with BurstReadFile
    by_read, by_burst = gcs.read_file("data.bin"), gcs.burst_file("/data.bin")
    # THEN both give exactly the file's bytes, and every session was closed
    assert by_read == expected and by_burst == expected
    assert gcs.server.sessions == {}


def test_a_burst_is_paced_numbered_and_completes_after_35000_bytes(gcs):
    # GIVEN an open 100 kB file WHEN a burst is asked
    session, _ = gcs.open("data.bin")
    first = gcs.send(Op.BURST_READ_FILE, session=session, size=MAX_DATA)
    packets = list(first)
    while not packets[-1].burst_complete:
        more = gcs.tick(0.004)  # a 250 Hz loop
        assert len(more) <= 20
        packets += more
    # THEN no call emitted more than the budget, seq counts up from request + 1, offsets are contiguous
    assert len(first) == 20
    assert [p.seq for p in packets] == list(range(gcs.seq, gcs.seq + len(packets)))
    assert [p.offset for p in packets] == [i * MAX_DATA for i in range(len(packets))]
    # AND only the packet that passed 35000 bytes has burst_complete
    assert sum(p.size for p in packets[:-1]) < BURST_BYTES <= sum(p.size for p in packets)
    assert [p.burst_complete for p in packets[:-1]] == [0] * (len(packets) - 1)
    assert gcs.tick() == []


def test_crc32_is_the_mavlink_crc_of_the_file(gcs, tree):
    data = (tree / "data.bin").read_bytes()
    # WHEN the CRC of a file is asked
    r = gcs.one(Op.CALC_FILE_CRC32, b"data.bin\0")
    # THEN it is the MAVLink CRC-32 (start 0, no final XOR; zlib's differs), as MAVSDK computes it locally
    assert r.opcode == Op.ACK and r.size == 4
    assert int.from_bytes(r.data, "little") == reference_crc32(data) == crc32_mavlink(data)
    assert crc32_mavlink(data) != zlib.crc32(data)
    assert crc32_mavlink(b"hello ") == reference_crc32(b"hello ")
    assert crc32_mavlink(b"world", crc32_mavlink(b"hello ")) == reference_crc32(b"hello world")


def test_reading_at_or_past_the_end_is_eof(gcs):
    session, size = gcs.open("hello.txt")
    assert gcs.one(Op.READ_FILE, session=session, offset=size - 1, size=MAX_DATA).data == b"d"  # short read
    assert error_of(gcs.one(Op.READ_FILE, session=session, offset=size, size=10)) == Err.EOF
    assert error_of(gcs.one(Op.READ_FILE, session=session, offset=2**32 - 1, size=10)) == Err.EOF
    assert error_of(gcs.one(Op.BURST_READ_FILE, session=session, offset=size)) == Err.EOF


# ------------------------------------------------------------------------------------------------- confinement
@pytest.mark.parametrize("path", [b"../secret.txt", b"sub/../../secret.txt", b"/../secret.txt",
                                  b"./../secret.txt", b"out_link", b"dir_link/secret.txt", b"dir_link"])
@pytest.mark.parametrize("opcode", [Op.OPEN_FILE_RO, Op.CALC_FILE_CRC32, Op.LIST_DIRECTORY])
def test_escapes_from_the_root_are_file_protected_and_nothing_outside_is_read(gcs, path, opcode):
    # WHEN a path climbs out of the root or follows a symlink out of it
    r = gcs.one(opcode, path + b"\0")
    # THEN FileProtected, and no byte of the file outside ever left the server
    assert error_of(r) == Err.FILE_PROTECTED
    assert all(SECRET[:10] not in raw for raw in gcs.raw)
    assert gcs.server.sessions == {}


def test_absolute_paths_are_relative_to_the_root(gcs, tree):
    # WHEN an absolute host path is asked THEN it is looked up under the root (and not found there)
    assert error_of(gcs.one(Op.OPEN_FILE_RO, str(tree.parent / "secret.txt").encode())) == Err.FILE_NOT_FOUND
    assert error_of(gcs.one(Op.OPEN_FILE_RO, b"/etc/passwd")) == Err.FILE_NOT_FOUND
    # AND a symlink that stays inside the root is served
    assert gcs.read_file("/in_link") == b"hello world"


def test_a_path_ends_at_its_first_nul(gcs):
    # WHEN a path carries bytes after a NUL THEN only the part before it counts (a C string, as PX4 reads it)
    assert gcs.read_file("hello.txt\0../../secret.txt") == b"hello world"
    # AND the store itself refuses a NUL it is handed
    with pytest.raises(FtpError) as e:
        gcs.server.fs.size("hello.txt\0x")
    assert e.value.code == Err.FILE_PROTECTED


def test_the_store_refuses_to_serve_the_host_root():
    with pytest.raises(ValueError):
        RootedFileStore("/")


def test_long_names(gcs, tree):
    # GIVEN a file with a 200-character name and one whose name is too long for any listing packet
    name = "n" * 200
    (tree / "sub" / name).write_bytes(b"long")
    (tree / "sub" / ("z" * 250)).write_bytes(b"longer")
    # WHEN the folder is listed THEN the 200-char entry is there, the 250-char one is an S, indexes are stable
    assert gcs.list_dir("sub") == [b"S", b"S", b"Finner.txt\t5", b"F" + name.encode() + b"\t4", b"S"]
    # AND the 200-char file can be read
    assert gcs.read_file(f"sub/{name}") == b"long"
    # AND a request whose size exceeds the 239 data bytes is InvalidDataSize
    assert error_of(gcs.one(Op.OPEN_FILE_RO, b"a" * MAX_DATA, size=MAX_DATA + 1)) == Err.INVALID_DATA_SIZE


# ------------------------------------------------------------------------------------------------- sessions
def test_sessions_are_limited_and_bound_to_their_client(server, gcs):
    # GIVEN three clients holding the three sessions
    other, third = Client(server, 246, 190), Client(server, 245, 191)
    held = [c.open("hello.txt")[0] for c in (gcs, other, third)]
    assert held == [0, 1, 2]
    # WHEN a fourth open arrives THEN NoSessionsAvailable
    assert error_of(gcs.one(Op.OPEN_FILE_RO, b"hello.txt\0")) == Err.NO_SESSIONS_AVAILABLE
    # AND a client cannot read or close another's session
    assert error_of(gcs.one(Op.READ_FILE, session=1, size=10)) == Err.INVALID_SESSION
    assert error_of(gcs.one(Op.TERMINATE_SESSION, session=2)) == Err.INVALID_SESSION
    assert error_of(gcs.one(Op.BURST_READ_FILE, session=2)) == Err.INVALID_SESSION
    # AND once closed, a session is invalid for its own client too; the lowest free id is reused
    assert other.one(Op.TERMINATE_SESSION, session=1).opcode == Op.ACK
    assert error_of(other.one(Op.READ_FILE, session=1, size=10)) == Err.INVALID_SESSION
    assert other.open("hello.txt")[0] == 1
    # AND a NoSessionsAvailable NAK is not cached: the very same request succeeds once a session is free
    assert error_of(gcs.one(Op.OPEN_FILE_RO, b"data.bin\0", seq=99)) == Err.NO_SESSIONS_AVAILABLE
    assert third.one(Op.TERMINATE_SESSION, session=2).opcode == Op.ACK
    assert gcs.one(Op.OPEN_FILE_RO, b"data.bin\0", seq=99).session == 2
    # AND ResetSessions closes them all
    assert gcs.one(Op.RESET_SESSIONS).opcode == Op.ACK and server.sessions == {}


def test_a_session_never_closed_expires_after_the_idle_time(gcs):
    # GIVEN a client that opens a file and vanishes
    session, _ = gcs.open("hello.txt")
    opened = gcs.now
    # WHEN 29 s pass THEN the session is still open; after 30 s THEN it is closed
    gcs.now = opened + 29.0
    gcs.tick(0.0)
    assert gcs.server.sessions == {session: (245, 190)}
    gcs.now = opened + 30.5
    gcs.tick(0.0)
    assert gcs.server.sessions == {} and gcs.server.counts["expired"] == 1
    assert error_of(gcs.one(Op.READ_FILE, session=session, size=10)) == Err.INVALID_SESSION


# ------------------------------------------------------------------------------------------------- protocol
@pytest.mark.parametrize("opcode", [17, 42, 127, 128, 129, 255])
def test_unknown_opcodes_are_unknown_command(gcs, opcode):
    r = gcs.one(opcode)
    assert error_of(r) == Err.UNKNOWN_COMMAND and r.req_opcode == opcode


def test_none_is_always_acked(gcs):
    r = gcs.one(Op.NONE)
    assert r.opcode == Op.ACK and r.size == 0 and r.req_opcode == Op.NONE


def test_a_repeated_request_gets_the_identical_reply_and_is_not_run_again(gcs):
    # GIVEN an OpenFileRO whose ACK the client lost
    gcs.one(Op.OPEN_FILE_RO, b"hello.txt\0", seq=7)
    first = gcs.raw[-1]
    # WHEN the same request (same seq) is sent again THEN the very same reply comes back, no second session opens
    gcs.one(Op.OPEN_FILE_RO, b"hello.txt\0", seq=7)
    assert gcs.raw[-1] == first and gcs.server.sessions == {0: (245, 190)}
    assert gcs.server.counts["repeats"] == 1
    # AND a NAK is repeated the same way
    assert error_of(gcs.one(Op.OPEN_FILE_RO, b"missing.txt\0", seq=8)) == Err.FILE_NOT_FOUND
    nak1 = gcs.raw[-1]
    gcs.one(Op.OPEN_FILE_RO, b"missing.txt\0", seq=8)
    assert gcs.raw[-1] == nak1 and gcs.server.counts["repeats"] == 2
    # AND the same seq with other content is a new request
    assert gcs.one(Op.OPEN_FILE_RO, b"hello.txt\0", seq=8).session == 1
    # AND the same seq from another client is a new request of that client
    other = Client(gcs.server, 246, 1)
    assert other.one(Op.NONE, seq=7).opcode == Op.ACK


@pytest.mark.parametrize("path", [b"@PARAM/param.pck\0", b"@PARAM/param.pck?withdefaults=1\0",
                                  b"/@PARAM/param.pck\0"])
def test_the_packed_parameter_file_is_not_found(gcs, path):
    assert error_of(gcs.one(Op.OPEN_FILE_RO, path)) == Err.FILE_NOT_FOUND


def test_mav_log_is_the_log_folder(gcs):
    assert gcs.list_dir("@MAV_LOG") == [b"S", b"S", b"D2024-01-01"]
    assert gcs.read_file("@MAV_LOG/2024-01-01/12_00_00.ulg") == b"ULog" * 10


def test_requests_to_another_vehicle_are_ignored(tree):
    gcs = Client(FtpServer(RootedFileStore(tree), target=(1, 1)))
    assert gcs.send(Op.NONE, target=(2, 1)) == [] and gcs.send(Op.NONE, target=(1, 5)) == []
    assert gcs.one(Op.NONE, target=(1, 0)).opcode == Op.ACK and gcs.one(Op.NONE, target=(0, 1)).opcode == Op.ACK


# ------------------------------------------------------------------------------------------------- writing
def test_writes_outside_the_writable_subtree_are_file_protected(gcs, tree):
    for opcode, data in [(Op.CREATE_FILE, b"new.txt"), (Op.OPEN_FILE_WO, b"hello.txt"), (Op.REMOVE_FILE, b"hello.txt"),
                         (Op.CREATE_DIRECTORY, b"newdir"), (Op.REMOVE_DIRECTORY, b"sub"),
                         (Op.TRUNCATE_FILE, b"hello.txt"), (Op.RENAME, b"hello.txt\0storage/h.txt"),
                         (Op.RENAME, b"storage/x\0hello.txt"), (Op.REMOVE_DIRECTORY, b"storage"),
                         (Op.CREATE_FILE, b"storage/../new.txt"), (Op.REMOVE_FILE, b"@MAV_LOG/2024-01-01/12_00_00.ulg")]:
        assert error_of(gcs.one(opcode, data + b"\0")) == Err.FILE_PROTECTED, (opcode, data)
    # THEN nothing changed on disk
    assert (tree / "hello.txt").read_bytes() == b"hello world" and not (tree / "new.txt").exists()
    assert (tree / "storage").is_dir() and (tree / "sub").is_dir()


def test_a_file_written_into_storage_reads_back(gcs, tree):
    # WHEN a client creates, writes, and closes a file in the writable subtree, as MAVSDK uploads
    r = gcs.one(Op.CREATE_FILE, b"storage/up.bin\0")
    assert r.opcode == Op.ACK, nak(r)
    payload = bytes(range(256)) * 3
    for ofs in range(0, len(payload), MAX_DATA):
        w = gcs.one(Op.WRITE_FILE, payload[ofs:ofs + MAX_DATA], session=r.session, offset=ofs)
        assert w.opcode == Op.ACK and int.from_bytes(w.data, "little") == len(payload[ofs:ofs + MAX_DATA])
    assert error_of(gcs.one(Op.READ_FILE, session=r.session, size=10)) == Err.FAIL_ERRNO  # write-only session
    assert gcs.one(Op.TERMINATE_SESSION, session=r.session).opcode == Op.ACK
    # THEN it is on disk and reads back with the same bytes and CRC
    assert (tree / "storage" / "up.bin").read_bytes() == payload
    assert gcs.read_file("storage/up.bin") == payload
    assert int.from_bytes(gcs.one(Op.CALC_FILE_CRC32, b"storage/up.bin\0").data, "little") == reference_crc32(payload)
    # AND truncate, rename, mkdir, rmdir and remove work there
    assert gcs.one(Op.TRUNCATE_FILE, b"storage/up.bin\0", offset=10).opcode == Op.ACK
    assert gcs.one(Op.CREATE_DIRECTORY, b"storage/d\0").opcode == Op.ACK
    assert error_of(gcs.one(Op.CREATE_DIRECTORY, b"storage/d\0")) == Err.FILE_EXISTS
    assert gcs.one(Op.RENAME, b"storage/up.bin\0storage/d/moved.bin\0").opcode == Op.ACK
    assert (tree / "storage" / "d" / "moved.bin").read_bytes() == payload[:10]
    assert error_of(gcs.one(Op.REMOVE_DIRECTORY, b"storage/d\0")) == Err.FAIL_ERRNO  # not empty
    assert gcs.one(Op.REMOVE_FILE, b"storage/d/moved.bin\0").opcode == Op.ACK
    assert gcs.one(Op.REMOVE_DIRECTORY, b"storage/d\0").opcode == Op.ACK
    assert error_of(gcs.one(Op.REMOVE_FILE, b"storage/d/moved.bin\0")) == Err.FILE_NOT_FOUND
    assert list((tree / "storage").iterdir()) == []


def test_concurrent_bursts_share_the_budget_and_a_repeated_burst_request_does_not_restart(server, gcs, tree):
    # GIVEN two clients on one clock, each bursting the same file
    other = Client(server, 246, 190)
    s1, _ = gcs.open("data.bin")
    s2, _ = other.open("data.bin")
    other.now = gcs.now
    got = {245: gcs.send(Op.BURST_READ_FILE, session=s1, size=MAX_DATA, seq=50)}
    other.now = gcs.now
    got[246] = other.send(Op.BURST_READ_FILE, session=s2, size=MAX_DATA)
    # THEN the first call took the whole budget, the second only what 10 ms refilled
    assert len(got[245]) == 20 and 9 <= len(got[246]) <= 10
    # WHEN the first client repeats its burst request (its timer fired) while the burst streams
    other.now = gcs.now
    got[245] += gcs.send(Op.BURST_READ_FILE, session=s1, size=MAX_DATA, seq=50)
    for _ in range(60):
        gcs.now += 0.004
        out = server.tick(gcs.now)
        assert len(out) <= 5  # ≈ 4 a call: 1000 packets/s at a 250 Hz loop, shared by both bursts
        for msg in out:
            c = gcs if msg.target_system == 245 else other
            got[c.sysid] += c.replies([msg])
    # THEN each burst went on from where it was: offsets contiguous from 0, never back, seq counting up
    for sysid, packets in got.items():
        assert [p.offset for p in packets] == [i * MAX_DATA for i in range(len(packets))], sysid
        assert [p.seq for p in packets] == list(range(packets[0].seq, packets[0].seq + len(packets)))
    # AND together they never beat the budget: 20 at once, then 1000 packets/s
    assert len(got[245]) + len(got[246]) <= 20 + 1000 * 0.25 + 1
    assert min(len(got[245]), len(got[246])) > 60  # round robin: neither starves


def test_bursts_take_turns_even_when_the_budget_is_one_packet_a_call(tree):
    # GIVEN a budget of a single packet per call and two clients bursting
    server = FtpServer(RootedFileStore(tree), packets_per_tick=1, packets_per_s=50.0)
    a, b = Client(server, 245, 190), Client(server, 246, 190)
    for c in (a, b):
        c.now = 0.0
        session, _ = c.open("data.bin")
        c.send(Op.BURST_READ_FILE, session=session, size=MAX_DATA)
    # WHEN the loop ticks THEN the packets alternate between the clients
    order = [msg.target_system for k in range(1, 11) for msg in server.tick(1.0 + k * 0.025)]
    assert len(order) >= 9 and all(x != y for x, y in itertools.pairwise(order)), order


def test_an_open_takes_the_session_id_the_client_proposes_when_it_is_free(server, tree):
    # GIVEN MAVProxy's FTP client, which picks its own session id (62) and routes the replies by it (ArduPilot's
    # server takes it); before, every open answered the lowest free id, 0, and MAVProxy timed out
    mavproxy, other = Client(server, 255, 230), Client(server, 246, 190)
    # WHEN it opens a file proposing session 62
    r = mavproxy.one(Op.OPEN_FILE_RO, b"hello.txt\0", session=62)
    # THEN the session is 62, and reads on it work
    assert r.opcode == Op.ACK and r.session == 62, nak(r)
    assert mavproxy.one(Op.READ_FILE, session=62, size=5).data == b"hello"
    # AND another client proposing the same id while it is open gets a free one instead
    r2 = other.one(Op.OPEN_FILE_RO, b"hello.txt\0", session=62)
    assert r2.opcode == Op.ACK and r2.session not in (62,)
    assert mavproxy.one(Op.TERMINATE_SESSION, session=62).opcode == Op.ACK
