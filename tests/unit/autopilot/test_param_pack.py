"""The packed parameter file (@PARAM/param.pck) alone and over MAVLink FTP (GIVEN / WHEN / THEN): the bytes of
PX4's and ArduPilot's layout, prefix-compressed names, defaults where they differ, every malformed file refused by
name; a download that decodes to the parameter protocol's values bit for bit; an upload set all or none."""
from __future__ import annotations

import struct

import pytest

from autopilot.core.params import INT32, ParamDef, ParamError, ParamStore
from autopilot.mavlink import param_pack as pp
from autopilot.mavlink.ftp import MAX_DATA, Err, FtpServer, Op, crc32_mavlink
from autopilot.mavlink.param_protocol import ParamProtocol
from autopilot.storage.ftproot import RootedFileStore
from tests.unit.autopilot.test_ftp import Client, error_of, nak


def one_float(name: str, value: float) -> bytes:
    """PX4's test encode_one_float: the header's third field is the file's length."""
    body = bytes([4, (len(name) - 1) << 4]) + name.encode() + struct.pack("<f", value)
    return struct.pack("<HHH", 0x671B, 1, 6 + len(body)) + body


def test_one_float_has_px4s_bytes_and_reads_back():
    # GIVEN one float WHEN packed THEN the bytes are those PX4's test builds by hand (but for the third field)
    got = pp.pack([pp.PackedParam("MPC_XY_VEL_MAX", pp.FLOAT, 12.0)])
    assert got[6:] == one_float("MPC_XY_VEL_MAX", 12.0)[6:] and got[:4] == one_float("MPC_XY_VEL_MAX", 12.0)[:4]
    # AND PX4's hand-built file reads back as that parameter
    assert pp.unpack(one_float("MPC_XY_VEL_MAX", 12.0)) == [pp.PackedParam("MPC_XY_VEL_MAX", pp.FLOAT, 12.0)]


def test_names_share_their_prefix_with_the_previous_one_and_round_trip():
    # GIVEN names with common prefixes, one a prefix of the previous, ints and floats
    params = [pp.PackedParam("MPC_Z_VEL_MAX_UP", pp.FLOAT, 3.0), pp.PackedParam("MPC_Z_VEL_MAX_DN", pp.FLOAT, 1.0),
              pp.PackedParam("MPC_Z", pp.INT32, -7.0), pp.PackedParam("NAV_RCL_ACT", pp.INT32, 2.0)]
    data = pp.pack(params)
    # THEN the second entry stores only what differs ("DN" after 14 shared characters)
    second = 6 + 2 + 16 + 4
    assert data[second + 1] == 14 | (2 - 1) << 4 and data[second + 2:second + 4] == b"DN"
    # AND everything reads back, types and values exact
    assert pp.unpack(data) == params


def test_with_defaults_an_entry_carries_its_default_only_where_it_differs():
    params = [pp.PackedParam("A_CHANGED", pp.FLOAT, 2.5, 1.0), pp.PackedParam("B_SAME", pp.INT32, 4.0, 4.0)]
    data = pp.pack(params, with_defaults=True)
    assert struct.unpack_from("<H", data)[0] == pp.MAGIC_DEFAULTS
    got = pp.unpack(data)
    assert got == [pp.PackedParam("A_CHANGED", pp.FLOAT, 2.5, 1.0), pp.PackedParam("B_SAME", pp.INT32, 4.0, None)]
    assert pp.unpack(pp.pack(params))[0].default is None  # without: no defaults at all


def test_padding_between_entries_is_skipped():
    data = pp.pack([pp.PackedParam("X_ONE", pp.INT32, 1.0), pp.PackedParam("X_TWO", pp.INT32, 2.0)])
    first_end = 6 + 2 + 5 + 4
    padded = data[:first_end] + b"\0\0\0" + data[first_end:]
    assert [p.name for p in pp.unpack(padded)] == ["X_ONE", "X_TWO"]


@pytest.mark.parametrize("data,needle", [
    (b"\x1b\x67\x01", "shorter than the 6-byte header"),
    (struct.pack("<HHH", 0x1234, 0, 0), "magic 0x1234"),
    (one_float("ABC", 1.0)[:-1], "cut off"),
    (struct.pack("<HHH", 0x671B, 2, 0) + one_float("ABC", 1.0)[6:], "counts 2 entries, the file has 1"),
    (struct.pack("<HHH", 0x671B, 1, 0) + bytes([7, 0x20]) + b"ABC" + bytes(4), "unknown type 7"),
    (struct.pack("<HHH", 0x671B, 1, 0) + bytes([4, 0x25]) + b"ABC" + bytes(4), "does not fit"),  # common 5 > 0
    (struct.pack("<HHH", 0x671B, 2, 0) + one_float("ABC", 1.0)[6:] + bytes([4, 0x03 | 0xD0]) + b"D" * 14 + bytes(4),
     "does not fit"),  # 3 + 14 > 16
    (struct.pack("<HHH", 0x671B, 2, 0) + one_float("ABC", 1.0)[6:] * 2, "ABC given twice"),
    (struct.pack("<HHH", 0x671B, 1, 0) + bytes([4, 0x20]) + b"\xffBC" + bytes(4), "not ASCII"),
])
def test_a_malformed_file_is_refused_with_the_place_and_the_reason(data, needle):
    with pytest.raises(pp.PackError, match=needle):
        pp.unpack(data)


def test_what_cannot_be_packed_is_refused_before_any_byte():
    for bad in (pp.PackedParam("", pp.FLOAT, 1.0), pp.PackedParam("X" * 17, pp.FLOAT, 1.0),
                pp.PackedParam("X", 9, 1.0), pp.PackedParam("X", pp.INT32, 1.5)):
        with pytest.raises(ValueError):
            pp.pack([bad])


# ------------------------------------------------------------------------------------------------- over FTP
DEFS = [ParamDef("MPC_XY_VEL_MAX", 12.0, 0.0, 20.0, "m/s", "speed"),
        ParamDef("MPC_XY_CRUISE", 5.0, 0.0, 20.0, "m/s", "cruise"),
        ParamDef("NAV_RCL_ACT", 2, 0, 6, "", "action", INT32),
        ParamDef("SYS_FAILURE_EN", 0, 0, 1, "", "failure injection", INT32)]


class Host:
    """The vehicle's side (process.py's _ParamFiles) over a real ParamProtocol."""

    def __init__(self, proto: ParamProtocol) -> None:
        self.proto = proto

    def pack(self, with_defaults: bool) -> bytes:
        return self.proto.pack(with_defaults)

    def load(self, data: bytes) -> str:
        return self.proto.load(data)


@pytest.fixture
def vehicle(tmp_path):
    store = ParamStore(DEFS)

    def check(name: str, value: float) -> float:
        if name == "MPC_XY_CRUISE" and value > store["MPC_XY_VEL_MAX"]:  # a cross-parameter rule
            raise ParamError(f"MPC_XY_CRUISE {value:g} above MPC_XY_VEL_MAX")
        return store.check(name, value)
    proto = ParamProtocol(store, check)
    client = Client(FtpServer(RootedFileStore(tmp_path), params=Host(proto)))
    return store, proto, client


def upload(gcs: Client, data: bytes, path: bytes = b"@PARAM/param.pck\0"):
    r = gcs.one(Op.CREATE_FILE, path)
    assert r.opcode == Op.ACK, nak(r)
    for ofs in range(0, len(data), MAX_DATA):
        assert gcs.one(Op.WRITE_FILE, data[ofs:ofs + MAX_DATA], session=r.session, offset=ofs).opcode == Op.ACK
    return gcs.one(Op.TERMINATE_SESSION, session=r.session)


def test_a_download_is_every_parameter_bit_for_bit_as_param_value_carries_it(vehicle):
    # GIVEN a vehicle with a changed float and int
    store, proto, gcs = vehicle
    store.set("MPC_XY_VEL_MAX", 10.1)
    store.set("NAV_RCL_ACT", 3)
    # WHEN the packed file is downloaded with defaults, by burst and by reads
    data = gcs.burst_file("@PARAM/param.pck?withdefaults=1")
    assert data == gcs.read_file("@PARAM/param.pck?withdefaults=1")
    magic, num, total = struct.unpack_from("<HHH", data)
    got = {p.name: p for p in pp.unpack(data)}
    # THEN it has every parameter (num == total), and each value's bits are PARAM_VALUE's (float32; int32)
    assert magic == pp.MAGIC_DEFAULTS and num == total == len(store) and list(got) == store.order
    for name in store.order:
        wire = proto.value_msg(name).param_value
        assert struct.pack("<f", got[name].value) == struct.pack("<f", wire) if got[name].type == pp.FLOAT else \
            struct.pack("<i", int(got[name].value)) == struct.pack("<f", wire)
    # AND defaults only where changed
    assert got["MPC_XY_VEL_MAX"].default == 12.0 and got["MPC_XY_CRUISE"].default is None
    # AND the CRC answered is the CRC of that file
    crc = int.from_bytes(gcs.one(Op.CALC_FILE_CRC32, b"@PARAM/param.pck?withdefaults=1\0").data, "little")
    assert crc == crc32_mavlink(data)


def test_an_uploaded_file_sets_its_parameters_and_announces_them(vehicle):
    store, proto, gcs = vehicle
    data = pp.pack([pp.PackedParam("MPC_XY_VEL_MAX", pp.FLOAT, 13.0), pp.PackedParam("NAV_RCL_ACT", pp.INT32, 5.0)])
    # WHEN it is uploaded into @PARAM
    assert upload(gcs, data).opcode == Op.ACK
    # THEN both are set, and announced to every link as a PARAM_SET's value is
    assert store["MPC_XY_VEL_MAX"] == pytest.approx(13.0) and store["NAV_RCL_ACT"] == 5.0
    assert {v.param_id for v in proto.pending(10)} >= {"MPC_XY_VEL_MAX", "NAV_RCL_ACT"}
    # AND PX4's own hand-built upload (third field = length) works too
    assert upload(gcs, one_float("MPC_XY_CRUISE", 6.0)).opcode == Op.ACK and store["MPC_XY_CRUISE"] == 6.0
    # AND MAVProxy's (param ftpload: the smallest type that holds the value, a float 11.0 as int8, an int as float)
    data = pp.pack([pp.PackedParam("MPC_XY_VEL_MAX", pp.INT8, 11.0), pp.PackedParam("NAV_RCL_ACT", pp.FLOAT, 1.0)])
    assert upload(gcs, data).opcode == Op.ACK and store["MPC_XY_VEL_MAX"] == 11.0 and store["NAV_RCL_ACT"] == 1.0


@pytest.mark.parametrize("entries,needle", [
    ([("MPC_XY_VEL_MAX", pp.FLOAT, 30.0)], "outside"),
    ([("NO_SUCH_PARAM", pp.FLOAT, 1.0)], "unknown parameter"),
    ([("NAV_RCL_ACT", pp.FLOAT, 1.5)], "integer parameter"),
    ([("SYS_FAILURE_EN", pp.INT32, 1.0), ("MPC_XY_CRUISE", pp.FLOAT, 15.0)], "above MPC_XY_VEL_MAX"),
])
def test_a_bad_upload_sets_nothing_and_is_naked_with_the_reason(vehicle, entries, needle):
    store, proto, gcs = vehicle
    before = dict(store.values)
    data = pp.pack([pp.PackedParam(*e) for e in entries])
    # WHEN the upload ends THEN it is NAKed (Fail), the reason names the problem, and no parameter changed
    assert error_of(upload(gcs, data)) == Err.FAIL
    assert needle in proto.load(data) and store.values == before


def test_garbage_uploaded_is_refused_and_other_param_paths_are_not_files(vehicle):
    store, proto, gcs = vehicle
    before = dict(store.values)
    assert error_of(upload(gcs, b"\x00garbage")) == Err.FAIL and store.values == before
    assert error_of(gcs.one(Op.OPEN_FILE_RO, b"@PARAM/other.pck\0")) == Err.FILE_NOT_FOUND
    assert error_of(gcs.one(Op.REMOVE_FILE, b"@PARAM/param.pck\0")) == Err.FILE_PROTECTED
    assert error_of(gcs.one(Op.TRUNCATE_FILE, b"@PARAM/param.pck\0")) == Err.FILE_PROTECTED
