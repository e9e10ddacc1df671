"""Component metadata (GIVEN / WHEN / THEN): the COMPONENT_METADATA message pymavlink lacks, the GENERAL and
PARAMETER JSON files against what mavlink's ``component_metadata/*.schema.json`` require, their serving over MAVLink
FTP, and the REQUEST_MESSAGE answer.

The schema rules below are restated from mavlink ``component_metadata/general.schema.json`` and
``parameter.schema.json`` (required keys, the keys allowed, their JSON types), plus what QGroundControl's
``CompInfoParam::setJson`` and MAVSDK's ``parse_component_metadata_general`` insist on (``version`` 1)."""
from __future__ import annotations

import json
import lzma
import math
import re
import struct

import pytest
from pymavlink.dialects.v20 import common, development

from autopilot.control.model import table1
from autopilot.core.params import INT32, ParamDef, ParamStore
from autopilot.mavlink import component_metadata as cm
from autopilot.mavlink.commands import Command, CommandHandler
from autopilot.mavlink.ftp import Err, FtpServer, Op, crc32_mavlink
from autopilot.mavlink.telemetry import StreamScheduler
from autopilot.storage.ftproot import RootedFileStore
from autopilot.vehicle import Vehicle
from autopilot.vehicle.parameters import GROUPS, all_params
from tests.unit.autopilot.test_ftp import Client, error_of, nak, reference_crc32

MAVLINK_C_HEADER_CRC_EXTRA = 182  # mavlink C library, common/mavlink_msg_component_metadata.h: ..._CRC 182


def groups() -> list[tuple[str, list[ParamDef]]]:
    return [(title, list(defs)) for title, _, defs in GROUPS]


def _fields_of(cls) -> list[tuple[str, str, int]]:
    """(type, name, array length) in wire order, from a pymavlink generated class."""
    types = dict(zip(cls.fieldnames, cls.fieldtypes))
    arrays = dict(zip(cls.ordered_fieldnames, cls.array_lengths))  # pymavlink lists these in wire order
    return [(types[n], n, arrays[n]) for n in cls.ordered_fieldnames]


# ------------------------------------------------------------------------------------------------ the message
@pytest.mark.parametrize("cls", [development.MAVLink_heartbeat_message, development.MAVLink_param_value_message,
                                 development.MAVLink_current_mode_message,
                                 development.MAVLink_available_modes_message,
                                 development.MAVLink_file_transfer_protocol_message,
                                 development.MAVLink_command_long_message],
                         ids=lambda c: c.msgname)
def test_crc_extra_reproduces_pymavlinks_for_messages_without_extensions(cls):
    # GIVEN a message pymavlink generated (no extension fields) WHEN its CRC_EXTRA is computed from its fields
    # THEN it is the one mavgen computed
    assert cm.crc_extra(cls.msgname, _fields_of(cls)) == cls.crc_extra


def test_component_metadata_crc_extra_is_the_mavlink_c_headers():
    # GIVEN common.xml's COMPONENT_METADATA fields WHEN the CRC_EXTRA is computed THEN it is the C library's value
    assert cm.COMPONENT_METADATA_CRC_EXTRA == MAVLINK_C_HEADER_CRC_EXTRA
    assert cm.MAVLink_component_metadata_message.crc_extra == MAVLINK_C_HEADER_CRC_EXTRA


def test_the_message_crosses_the_wire_with_its_crc_and_decodes_in_common_and_development():
    # GIVEN a COMPONENT_METADATA message
    uri = "mftp://[;comp=1]/etc/extras/component_general.json"
    msg = cm.component_metadata_message(123_456, 0xDEADBEEF, uri)
    # WHEN packed by a MAVLink 2 sender
    frame = msg.pack(development.MAVLink(None, srcSystem=1, srcComponent=1))
    # THEN the frame is msg 397, its payload the three fields in order (trailing zeros cut, MAVLink 2), and its
    # checksum the X.25 CRC over everything after the magic byte plus CRC_EXTRA 182
    assert frame[0] == 0xFD and int.from_bytes(frame[7:10], "little") == 397
    length = frame[1]
    payload = frame[10:10 + length].ljust(108, b"\0")
    assert struct.unpack("<II100s", payload) == (123_456, 0xDEADBEEF, uri.encode().ljust(100, b"\0"))
    crc = cm.x25_crc(frame[1:10 + length] + bytes([MAVLINK_C_HEADER_CRC_EXTRA]))
    assert int.from_bytes(frame[10 + length:12 + length], "little") == crc
    # AND both dialects the autopilot and the tests use decode it
    for dialect in (common, development):
        got = dialect.MAVLink(None).parse_buffer(frame)
        assert got is not None and len(got) == 1 and got[0].get_type() == "COMPONENT_METADATA"
        assert (got[0].time_boot_ms, got[0].file_crc, got[0].uri) == (123_456, 0xDEADBEEF, uri)


def test_a_frame_with_another_crc_extra_is_rejected():
    # GIVEN the same message signed off with a wrong CRC_EXTRA (what a sender with a bad definition would send)
    good = cm.component_metadata_message(1, 2, "mftp://x")
    wrong = type("Wrong", (cm.MAVLink_component_metadata_message,), {"crc_extra": 181})(1, 2, b"mftp://x")
    mav = development.MAVLink(None, srcSystem=1, srcComponent=1)
    # WHEN a receiver parses both THEN only the right one decodes
    rx = common.MAVLink(None)
    rx.robust_parsing = True
    assert [m.get_type() for m in rx.parse_buffer(good.pack(mav)) or []] == ["COMPONENT_METADATA"]
    assert [m.get_type() for m in rx.parse_buffer(wrong.pack(mav)) or []] == ["BAD_DATA"]


def test_a_uri_too_long_for_the_field_is_refused():
    # GIVEN a 100-character URI (no room for the NUL the spec requires) WHEN built THEN it is refused
    with pytest.raises(ValueError, match="at most 99"):
        cm.component_metadata_message(0, 0, "m" * 100)


# ------------------------------------------------------------------------------------------------ the files
GENERAL_KEYS = {"version", "vendorName", "modelName", "firmwareVersion", "hardwareVersion", "metadataTypes"}
TYPE_KEYS = {"type", "uri", "fileCrc", "uriFallback", "fileCrcFallback", "translationUri", "translationUriFallback"}
PARAM_KEYS = {"name": str, "type": str, "shortDesc": str, "longDesc": str, "units": str, "default": (int, float),
              "decimalPlaces": int, "min": (int, float), "max": (int, float), "increment": (int, float),
              "rebootRequired": bool, "group": str, "category": str, "volatile": bool, "values": list,
              "bitmask": list}
PARAM_TYPES = {"Uint8", "Int8", "Uint16", "Int16", "Uint32", "Int32", "Float"}
NAME = re.compile(r"^[\.\-a-zA-Z0-9_\{\}]{1,16}$")


@pytest.fixture(scope="module")
def files() -> cm.MetadataFiles:
    return cm.build(groups(), compid=1)


def _general(files: cm.MetadataFiles) -> dict:
    return json.loads(files.files[cm.GENERAL_FILE])


def _path_of(uri: str) -> str:
    """The FTP path of an mftp URI, as MAVSDK's uri_is_mavlinkftp cuts it."""
    assert uri.lower().startswith("mftp://")
    return re.sub(r"^\[;comp=\d+\]", "", uri[7:])


def test_the_general_file_has_the_schemas_required_keys_and_no_others(files):
    # GIVEN the vehicle's metadata WHEN the GENERAL file is read
    g = _general(files)
    # THEN version 1 (the version both clients accept) and metadataTypes are there, nothing the schema lacks
    assert g["version"] == 1 and isinstance(g["metadataTypes"], list) and set(g) <= GENERAL_KEYS
    for t in g["metadataTypes"]:
        assert {"type", "uri"} <= set(t) <= TYPE_KEYS
        assert isinstance(t["type"], int) and isinstance(t["uri"], str) and isinstance(t["fileCrc"], int)
    # AND it lists exactly the PARAMETER file, on component 1, with the CRC of the bytes served
    (p,) = g["metadataTypes"]
    assert p["type"] == cm.COMP_METADATA_TYPE_PARAMETER
    assert p["uri"] == "mftp://[;comp=1]/etc/extras/parameters.json.xz"
    assert p["fileCrc"] == reference_crc32(files.files[_path_of(p["uri"]).lstrip("/")])


def test_the_parameter_file_is_xz_json_meeting_the_schema(files):
    # GIVEN the served parameter file WHEN inflated as a client does (.xz)
    doc = json.loads(lzma.decompress(files.files[cm.PARAMETER_FILE + cm.XZ]))
    # THEN version 1 and parameters, and each entry has name and type, only schema keys of the schema's types
    assert set(doc) == {"version", "parameters"} and doc["version"] == 1
    for e in doc["parameters"]:
        assert {"name", "type"} <= set(e) <= set(PARAM_KEYS), e
        for key, v in e.items():
            want = PARAM_KEYS[key]
            assert isinstance(v, bool) if want is bool else isinstance(v, want) and not isinstance(v, bool), (e, key)
        assert NAME.match(e["name"]) and e["type"] in PARAM_TYPES, e


def test_every_parameter_is_described_with_its_declaration(files):
    # GIVEN the declared parameters WHEN the metadata is read
    doc = json.loads(lzma.decompress(files.files[cm.PARAMETER_FILE + cm.XZ]))
    by_name = {e["name"]: e for e in doc["parameters"]}
    declared = all_params()
    # THEN every one is there once, in serving order, with its type, unit, default and range exactly
    assert [e["name"] for e in doc["parameters"]] == [d.name for d in declared]
    for d in declared:
        e = by_name[d.name]
        assert e["type"] == ("Int32" if d.type == INT32 else "Float")
        assert e.get("units", "") == d.unit
        assert (e["default"], e["min"], e["max"]) == (d.default, d.min, d.max)
        if d.type == INT32:
            assert all(isinstance(e[k], int) for k in ("default", "min", "max")) and e["decimalPlaces"] == 0
        assert d.description.startswith(e["shortDesc"])
        assert ("disarmed" in e.get("longDesc", "")) == (not d.in_flight)


def test_descriptions_split_into_a_short_name_and_the_whole_text():
    # GIVEN a description of several sentences, and one of one sentence
    long = ParamDef("X_A", 1.0, 0.0, 2.0, "m", "Hover gain. Raised when the vehicle sinks.")
    one = ParamDef("X_B", 1, 0, 2, "", "Enable the thing", type=INT32, in_flight=False)
    # WHEN described THEN the first sentence is the short one, the whole text the long one
    a, b = cm.parameter_entry(long, "G"), cm.parameter_entry(one, "")
    assert a["shortDesc"] == "Hover gain" and a["longDesc"] == long.description and a["group"] == "G"
    assert b["shortDesc"] == "Enable the thing" and b["longDesc"] == "Can only be changed while disarmed."
    assert "group" not in b and "units" not in b


def test_an_unbounded_limit_is_left_out_not_written_as_infinity():
    # GIVEN a parameter without an upper bound WHEN described THEN max is absent (the type's range applies)
    e = cm.parameter_entry(ParamDef("X_C", 0.0, 0.0, math.inf, "s", "Delay"), "")
    assert "max" not in e and e["min"] == 0.0
    json.dumps(e, allow_nan=False)


def test_plain_json_when_not_compressed():
    # GIVEN the metadata of component 7 built without compression WHEN the GENERAL file is read
    f = cm.build(groups(), compid=7, compress=False)
    (p,) = json.loads(f.files[cm.GENERAL_FILE])["metadataTypes"]
    # THEN it points to plain JSON on component 7, and that file is the parameter JSON
    assert p["uri"] == "mftp://[;comp=7]/etc/extras/parameters.json" and f.uri.startswith("mftp://[;comp=7]/")
    assert json.loads(f.files[cm.PARAMETER_FILE])["version"] == 1 and p["fileCrc"] == reference_crc32(
        f.files[cm.PARAMETER_FILE])


# ------------------------------------------------------------------------------------------------ FTP
@pytest.fixture
def client(tmp_path, files) -> Client:
    (tmp_path / "etc").mkdir()  # a real folder beside the virtual files: they must not be confused
    (tmp_path / "etc" / "real.txt").write_bytes(b"real")
    return Client(FtpServer(RootedFileStore(tmp_path), extras=files.files))


def test_the_files_download_over_ftp_at_their_uris_and_crcs_match(client, files):
    # GIVEN the FTP server with the metadata WHEN a client follows the URIs, as MAVSDK and QGroundControl do
    general = client.burst_file(_path_of(files.uri))
    # THEN it gets the GENERAL file, whose CRC32 (the client's CalcFileCRC32 too) is the message's
    assert general == files.files[cm.GENERAL_FILE]
    assert reference_crc32(general) == files.crc == crc32_mavlink(general)
    r = client.one(Op.CALC_FILE_CRC32, _path_of(files.uri).encode() + b"\0")
    assert r.opcode == Op.ACK and int.from_bytes(r.data, "little") == files.crc, nak(r)
    # AND the parameter file listed there, by burst and by plain reads, with the CRC the GENERAL file gives
    (p,) = json.loads(general)["metadataTypes"]
    burst, read = client.burst_file(_path_of(p["uri"])), client.read_file(_path_of(p["uri"]))
    assert burst == read == files.files[cm.PARAMETER_FILE + cm.XZ] and reference_crc32(burst) == p["fileCrc"]
    # AND the real file beside them is still served
    assert client.read_file("/etc/real.txt") == b"real"


@pytest.mark.parametrize("op", [Op.CREATE_FILE, Op.OPEN_FILE_WO, Op.REMOVE_FILE, Op.TRUNCATE_FILE])
def test_the_metadata_files_cannot_be_written(client, files, op):
    # GIVEN the served metadata WHEN a client tries to change the GENERAL file THEN FileProtected, content unchanged
    assert error_of(client.one(op, b"/" + cm.GENERAL_FILE.encode() + b"\0")) == Err.FILE_PROTECTED
    assert client.read_file("/" + cm.GENERAL_FILE) == files.files[cm.GENERAL_FILE]


def test_renaming_onto_or_from_a_metadata_file_is_refused(client):
    # GIVEN a real file WHEN renamed onto a metadata path (or a metadata file renamed) THEN FileProtected
    for a, b in (("etc/real.txt", cm.GENERAL_FILE), (cm.GENERAL_FILE, "etc/x.json")):
        assert error_of(client.one(Op.RENAME, a.encode() + b"\0" + b.encode() + b"\0")) == Err.FILE_PROTECTED


def test_without_extras_the_paths_are_not_found(tmp_path):
    # GIVEN an FTP server without metadata WHEN the GENERAL file is opened THEN FileNotFound
    c = Client(FtpServer(RootedFileStore(tmp_path)))
    assert error_of(c.one(Op.OPEN_FILE_RO, b"/" + cm.GENERAL_FILE.encode() + b"\0")) == Err.FILE_NOT_FOUND


# ------------------------------------------------------------------------------------------------ REQUEST_MESSAGE
def _request(handler: CommandHandler, msg_id: float):
    nan = math.nan
    return handler.handle(Command(common.MAV_CMD_REQUEST_MESSAGE, (msg_id, nan, nan, nan, nan, nan, nan),
                                  (245, 190)), 0.0)


def test_request_message_397_answers_component_metadata(files):
    # GIVEN a command handler serving the metadata
    h = CommandHandler(Vehicle(table1(), ParamStore(all_params())), StreamScheduler())
    h.metadata = files
    # WHEN COMPONENT_METADATA is requested THEN ACCEPTED and the message, with the GENERAL file's URI and CRC
    out = _request(h, cm.MSG_ID_COMPONENT_METADATA)
    assert out.result == common.MAV_RESULT_ACCEPTED
    (msg,) = out.messages
    assert msg.get_type() == "COMPONENT_METADATA" and (msg.uri, msg.file_crc) == (files.uri, files.crc)


def test_without_metadata_the_request_is_denied_as_before():
    # GIVEN a command handler without metadata (no data folder: no FTP) WHEN 397 is requested THEN DENIED
    h = CommandHandler(Vehicle(table1(), ParamStore(all_params())), StreamScheduler())
    out = _request(h, cm.MSG_ID_COMPONENT_METADATA)
    assert out.result == common.MAV_RESULT_DENIED and not out.messages
