"""Parameters: declaration rules, validation, persistence; the PARAM protocol always answers (GIVEN / WHEN / THEN)."""
from __future__ import annotations

import json
import math

import pytest
from pymavlink.dialects.v20 import common as m

from autopilot.control.model import table1
from autopilot.core.params import INT32, ParamDef, ParamError, ParamStore
from autopilot.mavlink.param_protocol import ParamProtocol
from autopilot.storage.paramfile import ParamFile
from autopilot.vehicle import Vehicle
from autopilot.vehicle.parameters import all_params as vehicle_params


def test_every_declared_parameter_is_valid_and_unique():
    defs = vehicle_params()
    names = [d.name for d in defs]
    assert len(names) == len(set(names))
    assert all(len(n) <= 16 for n in names)
    assert {"MIS_TAKEOFF_ALT", "NDO_L_ROLL", "ATT_OMEGA_N", "ALT_KP", "POS_K", "COM_DISARM_LAND"} <= set(names)
    assert all(d.description and d.min <= d.default <= d.max for d in defs)


def test_bad_declarations_are_refused():
    with pytest.raises(ValueError, match="16"):
        ParamDef("A_NAME_FAR_TOO_LONG", 1, 0, 2, "", "x")
    with pytest.raises(ValueError, match="outside"):
        ParamDef("X", 5, 0, 2, "", "x")
    with pytest.raises(ValueError, match="twice"):
        ParamStore([ParamDef("X", 1, 0, 2, "", "x"), ParamDef("X", 1, 0, 2, "", "x")])


def _filed(path, *defs: ParamDef) -> tuple[ParamStore, ParamFile, list[str]]:
    store = ParamStore(list(defs))
    pf = ParamFile(store, path)
    problems = pf.load()
    store.on_change(pf.persist)
    return store, pf, problems


KP = ParamDef("ALT_KP", 4.0, 0.1, 50.0, "1/s^2", "kp")


def test_set_validates_and_persists_atomically(tmp_path):
    store, pf, _ = _filed(tmp_path / "p.json", KP, ParamDef("N", 1, 0, 3, "", "n", INT32))
    for bad in (math.nan, math.inf, 100.0, -1.0):
        with pytest.raises(ParamError):
            store.set("ALT_KP", bad)
    with pytest.raises(ParamError, match="integer"):
        store.set("N", 1.5)
    assert store["ALT_KP"] == 4.0
    store.set("ALT_KP", 5.0)
    assert pf.flush()  # the writer thread saves it (never the control loop)
    assert json.loads((tmp_path / "p.json").read_text()) == {"ALT_KP": 5.0}
    again, pf2, problems = _filed(tmp_path / "p.json", KP)
    assert problems == [] and again["ALT_KP"] == 5.0
    # back to the default: the file no longer holds it
    again.set("ALT_KP", 4.0)
    assert pf2.flush()
    assert json.loads((tmp_path / "p.json").read_text()) == {}


def test_a_run_only_override_is_never_persisted(tmp_path):
    # GIVEN a persisted value and an override applied before persistence is wired (the app's order)
    (tmp_path / "p.json").write_text('{"ALT_KP": 5.0}')
    store = ParamStore([KP, ParamDef("ALT_KD", 4.0, 0.1, 50.0, "1/s", "kd")])
    pf = ParamFile(store, tmp_path / "p.json")
    pf.load()
    store.set("ALT_KD", 6.0)  # --param ALT_KD=6 for this run
    store.on_change(pf.persist)
    # WHEN another parameter is set over MAVLink
    store.set("ALT_KP", 7.0)
    assert pf.flush()
    # THEN the file holds the MAVLink value, not the override
    assert json.loads((tmp_path / "p.json").read_text()) == {"ALT_KP": 7.0} and store["ALT_KD"] == 6.0


def test_saves_happen_off_the_caller_and_a_burst_is_coalesced(tmp_path, monkeypatch):
    # GIVEN a parameter file whose writes are slow (a 50 ms fsync)
    import time as _time
    store, pf, _ = _filed(tmp_path / "p.json", KP)
    real_save = pf.save

    def slow_save(data=None):
        _time.sleep(0.05)
        real_save(data)
    monkeypatch.setattr(pf, "save", slow_save)
    # WHEN 20 values are set in a row
    t0 = _time.perf_counter()
    for k in range(20):
        store.set("ALT_KP", 5.0 + 0.1 * k)
    dt = _time.perf_counter() - t0
    # THEN the caller never waited for the disk, the file ends with the last value, in fewer writes than sets
    assert dt < 0.05, dt
    assert pf.flush()
    assert json.loads((tmp_path / "p.json").read_text()) == {"ALT_KP": pytest.approx(6.9)}
    assert 1 <= pf.writes < 20


def test_a_corrupt_or_out_of_range_file_never_stops_the_vehicle(tmp_path):
    (tmp_path / "p.json").write_text('{"ALT_KP": 1000, "GONE": 1}')
    store, pf, problems = _filed(tmp_path / "p.json", KP)
    assert len(problems) == 2 and store["ALT_KP"] == 4.0 and pf.persisted == {}
    (tmp_path / "p.json").write_text("{not json")
    assert "unreadable" in ParamFile(store, tmp_path / "p.json").load()[0]
    (tmp_path / "p.json").write_text("[1, 2]")
    assert "not a JSON object" in ParamFile(store, tmp_path / "p.json").load()[0]


@pytest.fixture
def proto():
    v = Vehicle(table1(), ParamStore(vehicle_params()))
    return v, ParamProtocol(v.params, v.check_param)


def _set(name, value, ptype=m.MAV_PARAM_TYPE_REAL32):
    return m.MAVLink_param_set_message(1, 1, name.encode(), value, ptype)


@pytest.mark.parametrize("name,value,ptype,needle", [
    ("ALT_KP", 1000.0, m.MAV_PARAM_TYPE_REAL32, "outside"),
    ("ALT_KP", math.nan, m.MAV_PARAM_TYPE_REAL32, "finite"),
    ("NDO_L_ROLL", 10.0, m.MAV_PARAM_TYPE_REAL32, "3 * omega_n"),  # in range, but breaks the NDO gain rule
    ("ATT_OMEGA_N", 10.0, m.MAV_PARAM_TYPE_REAL32, "3 * omega_n"),  # in range, makes L = 25 too slow
    ("ATT_CTRL", 1.0, m.MAV_PARAM_TYPE_REAL32, "INT32"),  # wrong type
])
def test_refused_param_set_echoes_the_old_value_with_a_reason(proto, name, value, ptype, needle):
    v, p = proto
    old = v.params[name]
    msgs, why = p.set(_set(name, value, ptype))
    assert len(msgs) == 1 and msgs[0].param_value == old and needle in why
    assert v.params[name] == old


def test_accepted_param_set_is_echoed_and_applied_to_the_controller(proto):
    v, p = proto
    msgs, why = p.set(_set("ATT_OMEGA_N", 7.0))
    assert why == "" and msgs[0].param_value == pytest.approx(7.0) and v.params["ATT_OMEGA_N"] == 7.0
    msgs, why = p.set(_set("ATT_CTRL", 3.0, m.MAV_PARAM_TYPE_INT32))
    assert why == "" and v.snapshot().controller == "cascade"


def test_unknown_name_and_index_reads(proto):
    v, p = proto
    msgs, why = p.request_read(m.MAVLink_param_request_read_message(1, 1, b"NOPE", -1))
    assert msgs == [] and "unknown" in why
    msgs, why = p.request_read(m.MAVLink_param_request_read_message(1, 1, b"", 0))
    assert len(msgs) == 1 and msgs[0].param_index == 0
    p.request_list()
    first, rest = p.pending(10), p.pending(1000)
    assert len(first) == 10 and len(first) + len(rest) == len(v.params) + 1  # _HASH_CHECK first


def test_a_list_starts_with_px4s_hash_and_a_matching_hash_stops_it(proto):
    import struct

    from autopilot.mavlink.param_protocol import crc32_part
    v, p = proto
    # GIVEN a PARAM_REQUEST_LIST WHEN the dump starts THEN _HASH_CHECK comes first: UINT32, index 65535 (−1)
    p.request_list()
    h, *values = p.pending(10_000)
    assert h.param_id == "_HASH_CHECK" and h.param_type == m.MAV_PARAM_TYPE_UINT32 and h.param_index == 65535
    assert h.param_count == len(v.params) and len(values) == len(v.params)
    # AND its value is QGroundControl's cache hash of what was sent: crc32part over the names in order, each name
    # then the value's four bytes as sent (computed here independently, bit by bit)
    crc = 0
    for x in sorted(values, key=lambda x: x.param_id):
        crc = crc32_part(x.param_id.encode() + struct.pack("<f", x.param_value), crc)
    assert struct.unpack("<I", struct.pack("<f", h.param_value))[0] == crc
    # AND the CRC is PX4's crc32part: the reflected CRC-32 without inversions (zlib's inverts both ends)
    import zlib
    assert crc32_part(b"123456789") == zlib.crc32(b"123456789", 0xFFFFFFFF) ^ 0xFFFFFFFF
    # WHEN a ground station whose cache matched answers PARAM_SET _HASH_CHECK during a dump THEN the dump stops,
    # silently
    p.request_list()
    assert len(p.pending(5)) == 5
    msgs, why = p.set(_set("_HASH_CHECK", h.param_value, m.MAV_PARAM_TYPE_UINT32))
    assert msgs == [] and why == "" and p.pending(10_000) == []
    # AND a read of _HASH_CHECK by name answers the hash alone
    read, why = p.request_read(m.MAVLink_param_request_read_message(1, 1, b"_HASH_CHECK", -1))
    assert why == "" and [x.param_id for x in read] == ["_HASH_CHECK"] and read[0].param_value == h.param_value
    # AND a changed value changes the hash
    p.set(_set("GF_ACTION", 3.0, m.MAV_PARAM_TYPE_INT32))
    assert p.hash_msg().param_value != h.param_value


def test_without_the_hash_check_the_dump_goes_on(proto):
    v, p = proto
    p.set(_set("MAV_HASH_CHK_EN", 0.0, m.MAV_PARAM_TYPE_INT32))
    p.pending(10_000)
    p.request_list()
    p.pending(3)
    p.set(_set("_HASH_CHECK", 0.0, m.MAV_PARAM_TYPE_UINT32))
    assert len(p.pending(10_000)) == len(v.params) - 2


def test_integer_parameters_travel_bytewise_as_px4_sends_them(proto):
    # GIVEN MAVSDK's set_param_int (the integer's bytes in the float field) and an older C-cast ground station
    from autopilot.mavlink.param_protocol import int_to_wire, wire_to_int
    v, p = proto
    # WHEN GF_ACTION = 3 arrives bytewise THEN it is stored and echoed bytewise
    msgs, why = p.set(_set("GF_ACTION", int_to_wire(3), m.MAV_PARAM_TYPE_INT32))
    assert why == "" and v.params["GF_ACTION"] == 3 and wire_to_int(msgs[0].param_value) == 3
    # WHEN it arrives C-cast (3.0 → 1, i.e. 1.0) THEN it is understood and echoed the same way
    msgs, why = p.set(_set("GF_ACTION", 1.0, m.MAV_PARAM_TYPE_INT32))
    assert why == "" and v.params["GF_ACTION"] == 1 and msgs[0].param_value == 1.0
    # WHEN a value out of range arrives either way THEN it is refused with the value the sender meant
    assert "9" in p.set(_set("GF_ACTION", int_to_wire(9), m.MAV_PARAM_TYPE_INT32))[1]
    assert "outside" in p.set(_set("GF_ACTION", 9.0, m.MAV_PARAM_TYPE_INT32))[1] and v.params["GF_ACTION"] == 1
    # AND a read or a list sends integers bytewise
    read, _ = p.request_read(m.MAVLink_param_request_read_message(1, 1, b"GF_ACTION", -1))
    assert wire_to_int(read[0].param_value) == 1
