"""The vehicle side of MAVLink FTP (FILE_TRANSFER_PROTOCOL, msg 110) over a :class:`FileStore`. Pure: no I/O,
no clock; :meth:`FtpServer.handle` and :meth:`FtpServer.tick` return the messages to send.

Wire format and semantics: mavlink-devguide ``services/ftp.md`` and the newest PX4 ``mavlink_ftp.cpp``. Choices:

* Replies (seq = request seq + 1) go to the sender's sysid/compid. A request identical to the client's previous
  one (its reply was lost) gets the cached reply again, except NoSessionsAvailable (a retry must be able to open).
* Sessions: the id the opening request carries if it is free (ArduPilot's server takes it; MAVProxy routes its
  replies by it), else the lowest free one (MAVSDK always sends 0), bound to the opener's (sysid, compid), closed
  after ``session_idle_s`` without a request; ResetSessions closes all of them (spec, PX4).
* OpenFileRO fixes the size it answers: reads stop there. BurstReadFile streams through a packet budget shared
  round robin by all bursts; the packet reaching the end of file or :data:`BURST_BYTES` has burst_complete 1, a
  read error ends the burst with a NAK with burst_complete 1. A repeated burst request changes nothing while its
  burst streams; after it ended it runs again (PX4 does not cache bursts either).
* ListDirectory: ``S`` for ``.`` and ``..`` (entries 0, 1), then the entries sorted by name; an entry too long for
  any packet is sent as ``S`` so indexes stay put; a missing folder is FileNotFound. ListDirectoryWithTime (16,
  MAVSDK 4 tries it first): ``<F|D><name>\\t<size>\\t<mtime>``, folders with size 0 (PX4).
* CalcFileCRC32 is :func:`crc32_mavlink` (not zlib's CRC-32) of the whole file, computed at once.
* Write opcodes (both Rename paths) only strictly inside the store's writable subtree, else FileProtected;
  CreateFile truncates (spec); WriteFile answers the bytes written (PX4); nothing beyond :data:`MAX_WRITE_BYTES`.
* Paths are C strings (they end at the first NUL; MAVSDK sends one), relative to the store's root (leading ``/``,
  ``.`` and empty components dropped); ``..`` is FileProtected. ``@MAV_LOG[/...]`` is the store's log folder.
* ``@PARAM/param.pck`` (PX4, 2026; with ``?withdefaults=1`` the defaults too): every parameter in the packed
  format (mavlink/param_pack.py), built when the file is opened (reads and CRCs see that snapshot). A packed file
  written to ``@PARAM/param.pck`` (MAVSDK's upload into ``@PARAM``) sets its parameters when the session ends:
  all or none, the refusal a NAK (Fail) with the reason said by the vehicle. Any other ``@PARAM`` path is
  FileNotFound, as is the whole folder without a parameter host (clients then use the parameter protocol).
* ``extras``: read-only virtual files at fixed paths (the component metadata, ``etc/extras/...``): they shadow the
  store's files of the same path, are opened, read and CRC'd as files, never written, renamed or removed
  (FileProtected), and are not listed.
"""
from __future__ import annotations

import errno as errnos
import logging
import struct
import zlib
from collections import Counter, OrderedDict
from dataclasses import dataclass
from enum import IntEnum
from typing import Any, Callable, Protocol

from pymavlink.dialects.v20 import development as m

log = logging.getLogger(__name__)

MAX_DATA = 239  # [bytes] data per FTP payload (251 − 12 header bytes)
BURST_BYTES = 35_000  # [bytes] a burst ends once it has sent this much (PX4's empirical chunk)
MAX_CRC_BYTES = 64 * 2**20  # [bytes] largest file whose CRC is computed (synchronously)
MAX_WRITE_BYTES = 64 * 2**20  # [bytes] no write may end beyond this file offset
MAX_PARAM_FILE = 2**20  # [bytes] largest param.pck upload held in memory
CRC_CHUNK = 2**20  # [bytes] read size while computing a CRC
REPLY_CACHE_CLIENTS = 16  # clients whose last reply is kept for re-sending
_HEADER = struct.Struct("<HBBBBBxI")  # seq, session, opcode, size, req_opcode, burst_complete, padding, offset
_U32 = struct.Struct("<I")


class Op(IntEnum):
    """Payload opcodes (mavlink-devguide ``services/ftp.md``)."""

    NONE = 0
    TERMINATE_SESSION = 1
    RESET_SESSIONS = 2
    LIST_DIRECTORY = 3
    OPEN_FILE_RO = 4
    READ_FILE = 5
    CREATE_FILE = 6
    WRITE_FILE = 7
    REMOVE_FILE = 8
    CREATE_DIRECTORY = 9
    REMOVE_DIRECTORY = 10
    OPEN_FILE_WO = 11
    TRUNCATE_FILE = 12
    RENAME = 13
    CALC_FILE_CRC32 = 14
    BURST_READ_FILE = 15
    LIST_DIRECTORY_WITH_TIME = 16
    ACK = 128
    NAK = 129


class Err(IntEnum):
    """NAK error codes (data[0])."""

    NONE = 0
    FAIL = 1
    FAIL_ERRNO = 2
    INVALID_DATA_SIZE = 3
    INVALID_SESSION = 4
    NO_SESSIONS_AVAILABLE = 5
    EOF = 6
    UNKNOWN_COMMAND = 7
    FILE_EXISTS = 8
    FILE_PROTECTED = 9
    FILE_NOT_FOUND = 10


class FtpError(Exception):
    """A refusal to answer with NAK ``code`` (and ``errno`` when code is FAIL_ERRNO). FileStore methods raise only
    this, never OSError."""

    def __init__(self, code: Err, errno: int = 0) -> None:
        super().__init__(f"{code.name}" + (f" (errno {errno})" if code == Err.FAIL_ERRNO else ""))
        self.code, self.errno = code, errno


@dataclass(frozen=True, slots=True)
class Payload:
    """The FILE_TRANSFER_PROTOCOL payload: header fields and ``data`` (``size`` bytes of it are meaningful)."""

    seq: int
    session: int
    opcode: int
    size: int
    req_opcode: int
    burst_complete: int
    offset: int  # [bytes] file offset, or directory entry index
    data: bytes

    @classmethod
    def decode(cls, raw: bytes) -> Payload | None:
        """The payload in ``raw`` (the message's 251 bytes), or None if it is shorter than the header."""
        if len(raw) < _HEADER.size:
            return None
        seq, session, opcode, size, req_opcode, burst, offset = _HEADER.unpack_from(raw)
        return cls(seq, session, opcode, size, req_opcode, burst, offset, raw[_HEADER.size:_HEADER.size + size])

    def encode(self) -> bytes:
        """The 251 payload bytes (zero padded)."""
        head = _HEADER.pack(self.seq & 0xFFFF, self.session, self.opcode, self.size, self.req_opcode,
                            self.burst_complete, self.offset & 0xFFFFFFFF)
        return (head + self.data[:MAX_DATA]).ljust(_HEADER.size + MAX_DATA, b"\0")


def crc32_mavlink(data: bytes, crc: int = 0) -> int:
    """The MAVLink CRC-32 (mavlink-devguide ``guide/crc.md``; PX4 ``crc32part``, MAVSDK ``Crc32``): polynomial
    0xEDB88320 reflected, as zlib's, but starting at 0 and without the final inversion. Chain calls through
    ``crc``. zlib.crc32 inverts on entry and exit, so undo both."""
    return zlib.crc32(data, crc ^ 0xFFFFFFFF) ^ 0xFFFFFFFF


class FileStore(Protocol):
    """What the server needs of a file system. Paths are relative, ``/``-separated and normalised (no ``..``,
    ``.``, empty component or NUL; ``""`` is the root). Methods raise only :class:`FtpError`.

    ``listdir``: (name, is_dir, size [bytes], mtime [s since 1970]) of each entry worth showing, any order.
    ``size``: [bytes] of the regular file. ``read``: up to ``count`` bytes at ``offset`` (fewer at the end).
    ``log_dir``: the path ``@MAV_LOG`` stands for, or None. ``is_writable``: whether the path is strictly inside
    the writable subtree. ``create``: make the file if missing, empty it if ``truncate``; its size. ``write``:
    the bytes written at ``offset``. ``remove``, ``mkdir``, ``rmdir``, ``truncate`` (to ``length`` bytes) and
    ``rename`` do what they say.
    """

    def listdir(self, path: str) -> list[tuple[str, bool, int, int]]: ...
    def size(self, path: str) -> int: ...
    def read(self, path: str, offset: int, count: int) -> bytes: ...
    def log_dir(self) -> str | None: ...
    def is_writable(self, path: str) -> bool: ...
    def create(self, path: str, truncate: bool) -> int: ...
    def write(self, path: str, offset: int, data: bytes) -> int: ...
    def remove(self, path: str) -> None: ...
    def mkdir(self, path: str) -> None: ...
    def rmdir(self, path: str) -> None: ...
    def truncate(self, path: str, length: int) -> None: ...
    def rename(self, src: str, dst: str) -> None: ...


class ParamFiles(Protocol):
    """The vehicle's parameters as the ``@PARAM/param.pck`` file."""

    def pack(self, with_defaults: bool) -> bytes: ...  # every parameter, packed
    def load(self, data: bytes) -> str: ...  # set the packed file's parameters (all or none): "" or the refusal


PARAM_DIR, PARAM_FILE = "@PARAM", "param.pck"


def parse_path(data: bytes) -> str:
    """The normalised path a request's data carries (up to the first NUL); FileProtected if it climbs (``..``)."""
    text = data.split(b"\0", 1)[0].decode("utf-8", "surrogateescape")
    parts = [p for p in text.split("/") if p not in ("", ".")]
    if ".." in parts:
        raise FtpError(Err.FILE_PROTECTED)
    return "/".join(parts)


@dataclass
class _Burst:
    seq: int  # seq of the next packet
    offset: int  # [bytes] file offset of the next packet
    chunk: int  # [bytes] data per packet
    request: bytes  # the request that started it, to recognise a repeat
    sent: int = 0  # [bytes] sent so far in this burst


@dataclass
class _Session:
    sid: int
    client: tuple[int, int]  # (sysid, compid) of the opener
    path: str
    size: int  # [bytes] at open (read sessions: reads stop here)
    writable: bool
    last_s: float  # [s] last request or burst packet
    burst: _Burst | None = None
    data: bytearray | None = None  # a virtual file's bytes (@PARAM/param.pck), else the store's file


class FtpServer:
    """MAVLink FTP for one link (replies go back on the link the request came from).

    Args:
        fs: the file system served.
        max_sessions: open files at once, over all clients.
        session_idle_s: [s] a session without a request (or burst packet) this long is closed by :meth:`tick`.
        packets_per_tick: most burst packets one :meth:`handle` or :meth:`tick` call emits.
        packets_per_s: [1/s] refill rate of that budget, i.e. the sustained burst rate.
        target: (sysid, compid) of this vehicle; if given, requests addressed elsewhere are ignored.
        params: the parameters as ``@PARAM/param.pck`` (None: ``@PARAM`` is FileNotFound).
        extras: read-only virtual files, normalised path (no leading ``/``) → content.
    """

    def __init__(self, fs: FileStore, max_sessions: int = 3, session_idle_s: float = 30.0,
                 packets_per_tick: int = 20, packets_per_s: float = 1000.0,
                 target: tuple[int, int] | None = None, params: ParamFiles | None = None,
                 extras: dict[str, bytes] | None = None) -> None:
        self.fs, self.max_sessions, self.session_idle_s = fs, max_sessions, session_idle_s
        self.params = params
        self.extras: dict[str, bytes] = dict(extras or {})
        self.packets_per_tick, self.packets_per_s, self.target = packets_per_tick, packets_per_s, target
        self.counts: Counter[str] = Counter()  # diagnostics: requests, naks by name, repeats, expired, ...
        self._sessions: dict[int, _Session] = {}
        self._replies: OrderedDict[tuple[int, int], tuple[bytes, Payload]] = OrderedDict()
        self._tokens = float(packets_per_tick)
        self._refilled_s: float | None = None
        self._served = -1  # session id of the last burst packet
        self._ops: dict[int, Callable[[Payload, tuple[int, int], float], Payload | None]] = {
            Op.NONE: lambda r, c, t: self._ack(r),
            Op.TERMINATE_SESSION: self._terminate, Op.RESET_SESSIONS: lambda r, c, t: self._reset(r),
            Op.LIST_DIRECTORY: self._list, Op.LIST_DIRECTORY_WITH_TIME: lambda r, c, t: self._list(r, c, t, True),
            Op.OPEN_FILE_RO: self._open_ro, Op.READ_FILE: self._read,
            Op.BURST_READ_FILE: self._burst, Op.CALC_FILE_CRC32: self._crc,
            Op.CREATE_FILE: lambda r, c, t: self._open_w(r, c, t, truncate=True),
            Op.OPEN_FILE_WO: lambda r, c, t: self._open_w(r, c, t, truncate=False),
            Op.WRITE_FILE: self._write, Op.REMOVE_FILE: lambda r, c, t: self._path_op(r, self.fs.remove),
            Op.CREATE_DIRECTORY: lambda r, c, t: self._path_op(r, self.fs.mkdir),
            Op.REMOVE_DIRECTORY: lambda r, c, t: self._path_op(r, self.fs.rmdir),
            Op.TRUNCATE_FILE: self._truncate,
            Op.RENAME: self._rename,
        }

    @property
    def sessions(self) -> dict[int, tuple[int, int]]:
        """Open sessions: id → (sysid, compid) of their client."""
        return {sid: s.client for sid, s in self._sessions.items()}

    def handle(self, msg: Any, now_s: float) -> list[Any]:
        """The replies to one received message (only FILE_TRANSFER_PROTOCOL is acted on). ``now_s`` [s]."""
        if msg.get_type() != "FILE_TRANSFER_PROTOCOL":
            return []
        if self.target is not None and (msg.target_system not in (0, self.target[0])
                                        or msg.target_component not in (0, self.target[1])):
            return []
        raw = bytes(msg.payload)
        req = Payload.decode(raw)
        if req is None:
            self.counts["short_payload"] += 1
            return []
        client = (msg.get_srcSystem(), msg.get_srcComponent())
        self.counts["requests"] += 1
        key = raw[:_HEADER.size + min(req.size, MAX_DATA)]
        cached = self._replies.get(client)
        if cached is not None and cached[0] == key:
            self.counts["repeats"] += 1
            return [self._wrap(client, cached[1])]
        self._refill(now_s)
        if req.size > MAX_DATA:
            reply: Payload | None = self._nak(req, FtpError(Err.INVALID_DATA_SIZE))
        elif req.opcode not in self._ops:
            log.debug("ftp: unknown opcode %d from %s", req.opcode, client)
            reply = self._nak(req, FtpError(Err.UNKNOWN_COMMAND))
        else:
            try:
                reply = self._ops[req.opcode](req, client, now_s)
            except FtpError as e:
                reply = self._nak(req, e)
        if reply is None:  # a burst: it streams, nothing to cache
            self._replies.pop(client, None)
            s = self._sessions.get(req.session)
            return self._pump(now_s, [s] if s is not None else [])
        if reply.opcode == Op.NAK and reply.data[0] == Err.NO_SESSIONS_AVAILABLE:
            self._replies.pop(client, None)  # a retry must be able to open once a session is free (PX4)
            return [self._wrap(client, reply)]
        self._replies[client] = (key, reply)
        self._replies.move_to_end(client)
        while len(self._replies) > REPLY_CACHE_CLIENTS:
            self._replies.popitem(last=False)
        return [self._wrap(client, reply)]

    def tick(self, now_s: float) -> list[Any]:
        """Close idle sessions; the next burst packets (within the budget). Call every loop; ``now_s`` [s]."""
        for sid, s in list(self._sessions.items()):
            if s.burst is None and now_s - s.last_s > self.session_idle_s:
                del self._sessions[sid]
                self.counts["expired"] += 1
                log.info("ftp: session %d of %s closed after %.0f s idle", sid, s.client, now_s - s.last_s)
        self._refill(now_s)
        return self._pump(now_s, list(self._sessions.values()))

    # ------------------------------------------------------------------------------------------------ plumbing
    def _wrap(self, client: tuple[int, int], p: Payload) -> Any:
        return m.MAVLink_file_transfer_protocol_message(0, client[0], client[1], p.encode())

    def _ack(self, req: Payload, data: bytes = b"", session: int | None = None) -> Payload:
        return Payload(req.seq + 1, req.session if session is None else session, Op.ACK, len(data), req.opcode, 0,
                       req.offset, data)

    def _nak(self, req: Payload, e: FtpError, seq: int | None = None) -> Payload:
        """NAK ``e`` for ``req``; with ``seq`` given, the NAK that ends a burst (burst_complete 1, as PX4)."""
        self.counts[f"nak_{e.code.name.lower()}"] += 1
        data = bytes([e.code, e.errno & 0xFF]) if e.code == Err.FAIL_ERRNO else bytes([e.code])
        return Payload(req.seq + 1 if seq is None else seq, req.session, Op.NAK, len(data), req.opcode,
                       int(seq is not None), req.offset, data)

    def _refill(self, now_s: float) -> None:
        if self._refilled_s is not None and now_s > self._refilled_s:  # a clock going back adds nothing
            self._tokens = min(float(self.packets_per_tick),
                               self._tokens + (now_s - self._refilled_s) * self.packets_per_s)
        self._refilled_s = now_s

    def _resolve(self, data: bytes, writable: bool = False) -> str:
        path = parse_path(data)
        if path in self.extras:
            if writable:
                raise FtpError(Err.FILE_PROTECTED)
            return path
        head, _, rest = path.partition("/")
        if head == PARAM_DIR:
            if self.params is None or rest.partition("?")[0] != PARAM_FILE:
                raise FtpError(Err.FILE_NOT_FOUND)
            if writable:
                raise FtpError(Err.FILE_PROTECTED)  # written only by an upload session (CreateFile, WriteFile)
            return path  # the virtual file: the callers that serve it look for PARAM_DIR
        if head == "@MAV_LOG":
            logs = self.fs.log_dir()
            if logs is None:
                raise FtpError(Err.FILE_NOT_FOUND)
            path = "/".join(p for p in (logs, rest) if p)
        if writable and not self.fs.is_writable(path):
            self.counts["write_refused"] += 1
            raise FtpError(Err.FILE_PROTECTED)
        return path

    def _own(self, req: Payload, client: tuple[int, int], now_s: float, writable: bool | None = None) -> _Session:
        """The client's session ``req`` names; of the given kind (read or write) unless ``writable`` is None."""
        s = self._sessions.get(req.session)
        if s is None or s.client != client:
            raise FtpError(Err.INVALID_SESSION)
        if writable is not None and s.writable != writable:
            raise FtpError(Err.FAIL_ERRNO, errnos.EBADF)
        s.last_s = now_s
        return s

    def _new_session(self, client: tuple[int, int], path: str, size: int, writable: bool, now_s: float,
                     wanted: int) -> int:
        """A new session: the id the opening request carries when it is free (ArduPilot's server takes the
        client's id, and MAVProxy routes the replies by it), else the lowest free one (MAVSDK sends 0)."""
        if len(self._sessions) >= self.max_sessions:
            raise FtpError(Err.NO_SESSIONS_AVAILABLE)
        sid = wanted if wanted not in self._sessions else min(i for i in range(256) if i not in self._sessions)
        self._sessions[sid] = _Session(sid, client, path, size, writable, now_s)
        log.debug("ftp: session %d opened by %s for %r", sid, client, path)
        return sid

    # ------------------------------------------------------------------------------------------------ commands
    def _terminate(self, req: Payload, client: tuple[int, int], now_s: float) -> Payload:
        s = self._own(req, client, now_s)
        del self._sessions[s.sid]
        if s.writable and s.data is not None and self.params is not None:  # an uploaded param.pck: apply it
            why = self.params.load(bytes(s.data))
            if why:
                self.counts["param_upload_refused"] += 1
                log.warning("ftp: %s from %s refused: %s", s.path, client, why)
                raise FtpError(Err.FAIL)
            self.counts["param_uploads"] += 1
        return self._ack(req)

    def _virtual(self, path: str) -> bool:
        return path in self.extras or path.partition("/")[0] == PARAM_DIR

    def _pack(self, path: str) -> bytes:
        """A virtual file's content (an extra, or ``@PARAM/param.pck`` packed now)."""
        if path in self.extras:
            return self.extras[path]
        assert self.params is not None
        return self.params.pack(with_defaults="withdefaults=1" in path.partition("?")[2].split("&"))

    def _bytes(self, s: _Session, offset: int, count: int) -> bytes:
        """``count`` bytes of the session's file from ``offset``."""
        if s.data is not None:
            return bytes(s.data[offset:offset + count])
        return self.fs.read(s.path, offset, count)

    def _reset(self, req: Payload) -> Payload:
        self._sessions.clear()
        return self._ack(req)

    def _list(self, req: Payload, client: tuple[int, int], now_s: float, with_time: bool = False) -> Payload:
        entries = sorted(self.fs.listdir(self._resolve(req.data)))
        if req.offset >= len(entries) + 2:
            raise FtpError(Err.EOF)
        out = bytearray()
        for i in range(req.offset, len(entries) + 2):
            text = b"S"
            if i >= 2:
                name, is_dir, size, mtime = entries[i - 2]
                raw = (b"D" if is_dir else b"F") + name.encode("utf-8", "surrogateescape")
                if with_time:
                    text = raw + b"\t%d\t%d" % (0 if is_dir else size, max(0, min(mtime, 0xFFFFFFFF)))
                else:
                    text = raw if is_dir else raw + b"\t%d" % size
                if len(text) + 1 > MAX_DATA:
                    text = b"S"  # can never fit: skip it, keep the indexes
            if len(out) + len(text) + 1 > MAX_DATA:
                break
            out += text + b"\0"
        return self._ack(req, bytes(out))

    def _open_ro(self, req: Payload, client: tuple[int, int], now_s: float) -> Payload:
        path = self._resolve(req.data)
        if self._virtual(path):
            data = self._pack(path)
            sid = self._new_session(client, path, len(data), False, now_s, req.session)
            self._sessions[sid].data = bytearray(data)
            return self._ack(req, _U32.pack(len(data)), sid)
        size = self.fs.size(path)
        if size > 0xFFFFFFFF:
            raise FtpError(Err.FAIL)
        return self._ack(req, _U32.pack(size), self._new_session(client, path, size, False, now_s, req.session))

    def _read(self, req: Payload, client: tuple[int, int], now_s: float) -> Payload:
        s = self._own(req, client, now_s, writable=False)
        if req.offset >= s.size:
            raise FtpError(Err.EOF)
        count = min(req.size or MAX_DATA, MAX_DATA, s.size - req.offset)
        data = self._bytes(s, req.offset, count)[:count]
        if not data:
            raise FtpError(Err.EOF)
        return self._ack(req, data)

    def _burst(self, req: Payload, client: tuple[int, int], now_s: float) -> None:
        s = self._own(req, client, now_s, writable=False)
        key = req.encode()[:_HEADER.size + req.size]
        if s.burst is not None and s.burst.request == key:
            return  # a repeat of the burst that is streaming
        if req.offset >= s.size:
            raise FtpError(Err.EOF)
        s.burst = _Burst(req.seq + 1, req.offset, min(req.size or MAX_DATA, MAX_DATA), key)

    def _crc(self, req: Payload, client: tuple[int, int], now_s: float) -> Payload:
        path = self._resolve(req.data)
        if self._virtual(path):
            return self._ack(req, _U32.pack(crc32_mavlink(self._pack(path))))
        size = self.fs.size(path)
        if size > MAX_CRC_BYTES:
            raise FtpError(Err.FAIL)
        crc, offset = 0, 0
        while offset < size:
            chunk = self.fs.read(path, offset, min(CRC_CHUNK, size - offset))
            if not chunk:
                break
            crc, offset = crc32_mavlink(chunk, crc), offset + len(chunk)
        return self._ack(req, _U32.pack(crc))

    def _open_w(self, req: Payload, client: tuple[int, int], now_s: float, truncate: bool) -> Payload:
        path = self._resolve(req.data, writable=parse_path(req.data) in self.extras)
        if self._virtual(path):  # an upload of param.pck: collected, applied when the session ends
            sid = self._new_session(client, path, 0, True, now_s, req.session)
            self._sessions[sid].data = bytearray()
            return self._ack(req, _U32.pack(0), sid)
        path = self._resolve(req.data, writable=True)
        if len(self._sessions) >= self.max_sessions:
            raise FtpError(Err.NO_SESSIONS_AVAILABLE)  # before touching the file
        size = self.fs.create(path, truncate)
        return self._ack(req, _U32.pack(min(size, 0xFFFFFFFF)), self._new_session(client, path, size, True, now_s, req.session))

    def _write(self, req: Payload, client: tuple[int, int], now_s: float) -> Payload:
        s = self._own(req, client, now_s, writable=True)
        if req.offset + req.size > MAX_WRITE_BYTES:
            raise FtpError(Err.FAIL_ERRNO, errnos.EFBIG)
        if s.data is not None:
            if req.offset + req.size > MAX_PARAM_FILE:
                raise FtpError(Err.FAIL_ERRNO, errnos.EFBIG)
            if len(s.data) < req.offset:
                s.data.extend(bytes(req.offset - len(s.data)))
            s.data[req.offset:req.offset + req.size] = req.data
            return self._ack(req, _U32.pack(req.size))
        n = self.fs.write(s.path, req.offset, req.data)
        return self._ack(req, _U32.pack(n))

    def _path_op(self, req: Payload, op: Callable[[str], None]) -> Payload:
        if self._virtual(parse_path(req.data)):
            raise FtpError(Err.FILE_PROTECTED)
        op(self._resolve(req.data, writable=True))
        return self._ack(req)

    def _truncate(self, req: Payload, client: tuple[int, int], now_s: float) -> Payload:
        if req.offset > MAX_WRITE_BYTES:
            raise FtpError(Err.FAIL_ERRNO, errnos.EFBIG)
        self.fs.truncate(self._resolve(req.data, writable=True), req.offset)
        return self._ack(req)

    def _rename(self, req: Payload, client: tuple[int, int], now_s: float) -> Payload:
        first, sep, second = req.data.partition(b"\0")
        if not sep or not second.split(b"\0", 1)[0]:
            raise FtpError(Err.FAIL_ERRNO, errnos.EINVAL)
        self.fs.rename(self._resolve(first, writable=True), self._resolve(second, writable=True))
        return self._ack(req)

    # ------------------------------------------------------------------------------------------------ bursts
    def _pump(self, now_s: float, sessions: list[_Session]) -> list[Any]:
        """Burst packets, round robin over ``sessions`` (from the one after the last served), while the budget
        lasts."""
        out: list[Any] = []
        active = sorted((s for s in sessions if s.burst is not None), key=lambda s: (s.sid <= self._served, s.sid))
        while active and self._tokens >= 1.0:
            for s in list(active):
                if self._tokens < 1.0:
                    break
                self._tokens, self._served = self._tokens - 1.0, s.sid
                out.append(self._wrap(s.client, self._burst_packet(s, now_s)))
                if s.burst is None:
                    active.remove(s)
        return out

    def _burst_packet(self, s: _Session, now_s: float) -> Payload:
        b = s.burst
        assert b is not None
        s.last_s = now_s
        req = Payload(b.seq - 1, s.sid, Op.BURST_READ_FILE, 0, 0, 0, b.offset, b"")
        try:
            data = self._bytes(s, b.offset, min(b.chunk, s.size - b.offset))
        except FtpError as e:
            s.burst = None
            return self._nak(req, e, seq=b.seq)
        if not data:
            s.burst = None
            return self._nak(req, FtpError(Err.EOF), seq=b.seq)
        b.sent += len(data)
        done = b.offset + len(data) >= s.size or b.sent >= BURST_BYTES
        p = Payload(b.seq, s.sid, Op.ACK, len(data), Op.BURST_READ_FILE, int(done), b.offset, data)
        b.seq, b.offset = (b.seq + 1) & 0xFFFF, b.offset + len(data)
        if done:
            s.burst = None
        return p
