"""Component metadata (mavlink-devguide ``services/component_information.md``), as PX4 serves it. Pure: no I/O, no
clock.

A client (QGroundControl, MAVSDK's ComponentMetadata plugin) asks MAV_CMD_REQUEST_MESSAGE for COMPONENT_METADATA
(397) and gets the MAVLink FTP URI and CRC of the GENERAL metadata file; it downloads that file over FTP, reads its
``metadataTypes`` list and downloads each listed file. What this vehicle serves (virtual FTP files, see
:class:`MetadataFiles`):

* ``/etc/extras/component_general.json``: ``{"version": 1, "metadataTypes": [{"type": 1, "uri": ..., "fileCrc":
  ...}]}`` (mavlink ``component_metadata/general.schema.json``; PX4's ``generate_component_general.py``).
* ``/etc/extras/parameters.json.xz``: every declared parameter, version 1 of the PARAMETER format (the version
  QGroundControl and MAVSDK accept and PX4's ``parameters.json`` has; the field names are those of mavlink
  ``component_metadata/parameter.schema.json``): name, type (``Float`` / ``Int32``), shortDesc, longDesc, units,
  default, min, max, group (the declaring module's title).

The parameter file is ``.xz`` as PX4's (8 times smaller: it matters on a telemetry radio); the GENERAL file is
plain JSON (118 bytes; both clients inflate only names ending in ``.xz`` / ``.lzma`` and take the others as they
are). Every CRC is :func:`autopilot.mavlink.ftp.crc32_mavlink` of the exact bytes served, so the CRC in
COMPONENT_METADATA is what a client's CalcFileCRC32 of the GENERAL file answers. (PX4 differs in one detail: its
message CRC is over the uncompressed GENERAL file while it serves the ``.xz``; clients use the CRC only as a cache
key.) The metadata is static from boot (the parameter declarations), as the spec asks.

pymavlink 2.4.50 has COMPONENT_METADATA in no dialect: :class:`MAVLink_component_metadata_message` is defined here
from the message's XML definition (common.xml), with its CRC_EXTRA computed the way mavgen does
(:func:`crc_extra`), and registered in the ``common`` and ``development`` dialects' ``mavlink_map`` so that pymavlink decodes it.
"""
from __future__ import annotations

import json
import lzma
import math
import struct
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from pymavlink.dialects.v20 import common
from pymavlink.dialects.v20 import development as m

from autopilot.core.params import INT32, ParamDef
from autopilot.mavlink.ftp import crc32_mavlink

MSG_ID_COMPONENT_METADATA = 397
COMP_METADATA_TYPE_GENERAL = 0
COMP_METADATA_TYPE_PARAMETER = 1
URI_LEN = 100  # [bytes] COMPONENT_METADATA.uri, NUL terminated
EXTRAS_DIR = "etc/extras"  # the FTP folder PX4 serves its metadata from
GENERAL_FILE = f"{EXTRAS_DIR}/component_general.json"
PARAMETER_FILE = f"{EXTRAS_DIR}/parameters.json"  # with XZ appended when compressed
XZ = ".xz"


def x25_crc(data: bytes, crc: int = 0xFFFF) -> int:
    """The MAVLink packet checksum (CRC-16/MCRF4XX; mavlink-devguide ``guide/crc.md``): ``crc_accumulate`` over
    ``data`` from ``crc``."""
    for b in data:
        tmp = (b ^ crc) & 0xFF
        tmp = (tmp ^ (tmp << 4)) & 0xFF
        crc = ((crc >> 8) ^ (tmp << 8) ^ (tmp << 3) ^ (tmp >> 4)) & 0xFFFF
    return crc


def crc_extra(msgname: str, fields: Sequence[tuple[str, str, int]]) -> int:
    """The CRC_EXTRA byte of a message (mavlink-devguide ``guide/serialization.md``, "CRC_EXTRA calculation"):
    the X.25 CRC over ``"NAME "`` and, for each base field in wire order (extensions excluded), ``"type "``,
    ``"name "`` and, for an array, the byte ``array_length``; the two CRC bytes XORed. ``fields``: (C type
    without array suffix, e.g. ``uint32_t`` / ``char``, field name, array length or 0)."""
    crc = x25_crc(f"{msgname} ".encode())
    for ftype, name, array_len in fields:
        crc = x25_crc(f"{ftype} {name} ".encode(), crc)
        if array_len:
            crc = x25_crc(bytes([array_len]), crc)
    return (crc & 0xFF) ^ (crc >> 8)


# common.xml: time_boot_ms uint32_t [ms], file_crc uint32_t, uri char[100]; already in wire order (sorted by size)
COMPONENT_METADATA_FIELDS = (("uint32_t", "time_boot_ms", 0), ("uint32_t", "file_crc", 0), ("char", "uri", URI_LEN))
COMPONENT_METADATA_CRC_EXTRA = crc_extra("COMPONENT_METADATA", COMPONENT_METADATA_FIELDS)


# pymavlink's generated classes keep their field tables in mutable class attributes
# ruff: noqa: RUF012
class MAVLink_component_metadata_message(m.MAVLink_message):  # type: ignore[misc]
    """COMPONENT_METADATA (397): where the GENERAL metadata file is (``uri``, a MAVLink FTP or https URI) and
    its CRC32 (``file_crc``); ``time_boot_ms`` [ms] since boot. Laid out as pymavlink's generated classes are."""

    id = MSG_ID_COMPONENT_METADATA
    msgname = "COMPONENT_METADATA"
    fieldnames = ["time_boot_ms", "file_crc", "uri"]
    ordered_fieldnames = ["time_boot_ms", "file_crc", "uri"]
    fieldtypes = ["uint32_t", "uint32_t", "char"]
    fielddisplays_by_name: dict[str, str] = {}
    fieldenums_by_name: dict[str, str] = {}
    fieldunits_by_name: dict[str, str] = {"time_boot_ms": "ms"}
    native_format = bytearray(b"<IIc")
    orders = [0, 1, 2]
    lengths = [1, 1, 1]
    array_lengths = [0, 0, URI_LEN]
    crc_extra = COMPONENT_METADATA_CRC_EXTRA
    unpacker = struct.Struct(f"<II{URI_LEN}s")
    instance_field = None
    instance_offset = -1

    def __init__(self, time_boot_ms: int, file_crc: int, uri: bytes) -> None:
        m.MAVLink_message.__init__(self, MSG_ID_COMPONENT_METADATA, self.msgname)
        self._fieldnames = self.fieldnames
        self._instance_field = self.instance_field
        self._instance_offset = self.instance_offset
        self.time_boot_ms = time_boot_ms
        self.file_crc = file_crc
        self._uri_raw = uri
        self.uri = uri.split(b"\x00", 1)[0].decode("ascii", errors="replace")

    def pack(self, mav, force_mavlink1: bool = False) -> bytes:
        return self._pack(mav, self.crc_extra, self.unpacker.pack(self.time_boot_ms, self.file_crc, self._uri_raw),
                          force_mavlink1=force_mavlink1)


# pymavlink decodes a message id only if its dialect's map has it (and checks the CRC with that class's crc_extra);
# the ground links parse with ``common``, the messages are built from ``development``
for _dialect in (common, m):
    _dialect.mavlink_map.setdefault(MSG_ID_COMPONENT_METADATA, MAVLink_component_metadata_message)


def component_metadata_message(time_boot_ms: int, file_crc: int, uri: str) -> MAVLink_component_metadata_message:
    """COMPONENT_METADATA for the GENERAL file at ``uri`` (≤ 99 ASCII characters: the field must end in a NUL)."""
    raw = uri.encode("ascii")
    if len(raw) >= URI_LEN:
        raise ValueError(f"uri {uri!r} is {len(raw)} bytes; at most {URI_LEN - 1}")
    return MAVLink_component_metadata_message(time_boot_ms & 0xFFFFFFFF, file_crc & 0xFFFFFFFF, raw)


def mftp_uri(path: str, compid: int) -> str:
    """The MAVLink FTP URI of ``path`` on component ``compid``, as PX4 writes it: ``mftp://[;comp=1]/etc/...``."""
    return f"mftp://[;comp={compid}]/{path.lstrip('/')}"


def _number(v: float, integer: bool) -> int | float:
    return int(v) if integer else float(v)


def _short(description: str) -> str:
    """The first sentence, for QGroundControl's one-line name: up to the first ``.`` or ``;`` that is
    followed by a space, outside brackets, and ends a word of three letters or more (not ``e.g.``, not a
    leading ``...``)."""
    depth, word = 0, 0
    for i, ch in enumerate(description):
        if ch in "([":
            depth += 1
        elif ch in ")]":
            depth = max(depth - 1, 0)
        elif ch in ".;" and depth == 0 and word >= 3 and description[i + 1:i + 2] == " ":
            return description[:i]
        word = word + 1 if ch.isalnum() else 0
    return description


def parameter_entry(d: ParamDef, group: str) -> dict[str, object]:
    """One parameter of the PARAMETER metadata (only keys parameter.schema.json has)."""
    integer = d.type == INT32
    entry: dict[str, object] = {"name": d.name, "type": "Int32" if integer else "Float"}
    short = _short(d.description)
    if short:
        entry["shortDesc"] = short
    long = d.description if d.description != short else ""
    if not d.in_flight:
        long = (long.rstrip(".") + ". " if long else "") + "Can only be changed while disarmed."
    if long:
        entry["longDesc"] = long
    if d.unit:
        entry["units"] = d.unit
    entry["default"] = _number(d.default, integer)
    for key, v in (("min", d.min), ("max", d.max)):
        if math.isfinite(v):  # JSON has no infinity; without a bound the type's range applies (schema)
            entry[key] = _number(v, integer)
    if integer:
        entry["decimalPlaces"] = 0
    if group:
        entry["group"] = group
    return entry


def parameter_json(groups: Iterable[tuple[str, Sequence[ParamDef]]]) -> bytes:
    """The PARAMETER metadata file of ``groups`` ((group title, parameters) in serving order), UTF-8 JSON."""
    params = [parameter_entry(d, title) for title, defs in groups for d in defs]
    return _dump({"version": 1, "parameters": params})


def general_json(types: Iterable[tuple[int, str, bytes]]) -> bytes:
    """The GENERAL metadata file listing ``types``: (COMP_METADATA_TYPE, uri, the file's served bytes)."""
    listed = [{"type": t, "uri": uri, "fileCrc": crc32_mavlink(data)} for t, uri, data in types]
    return _dump({"version": 1, "metadataTypes": listed})


def _dump(obj: object) -> bytes:
    return json.dumps(obj, ensure_ascii=False, separators=(",", ":"), allow_nan=False).encode("utf-8")


@dataclass(frozen=True, slots=True)
class MetadataFiles:
    """The metadata a component serves: ``files`` (FTP path without leading ``/`` → bytes), the GENERAL file's
    ``uri`` and ``crc`` for COMPONENT_METADATA."""

    files: dict[str, bytes]
    uri: str
    crc: int

    def message(self, time_boot_ms: int) -> MAVLink_component_metadata_message:
        return component_metadata_message(time_boot_ms, self.crc, self.uri)


def xz(data: bytes) -> bytes:
    """``data`` as an ``.xz`` file, as PX4 writes its metadata (Python's lzma, preset 9, the default CRC64
    check)."""
    return lzma.compress(data, format=lzma.FORMAT_XZ, preset=9)


def build(groups: Iterable[tuple[str, Sequence[ParamDef]]], compid: int, compress: bool = True) -> MetadataFiles:
    """Every metadata file of this vehicle (component ``compid``), from its parameter declarations; with
    ``compress`` the parameter file is served as ``.xz`` (54 kB of JSON → 6.8 kB for 243 parameters)."""
    params = parameter_json(groups)
    params_path = PARAMETER_FILE + XZ if compress else PARAMETER_FILE
    if compress:
        params = xz(params)
    general = general_json([(COMP_METADATA_TYPE_PARAMETER, mftp_uri(params_path, compid), params)])
    return MetadataFiles({GENERAL_FILE: general, params_path: params}, mftp_uri(GENERAL_FILE, compid),
                         crc32_mavlink(general))
