"""PX4's ``test/mavsdk_tests/test_param_ftp.cpp`` (2026), ported case for case with PX4's checks: the parameters
downloaded as ``@PARAM/param.pck?withdefaults=1`` over MAVLink FTP (MAVSDK's Ftp plugin) match, bit for bit, what
the parameter protocol (MAVSDK's get_all_params) gives, and a one-parameter packed file uploaded into ``@PARAM``
sets it. The packed file is decoded with PX4's test's own rules (written here afresh), not the vehicle's code."""
from __future__ import annotations

import asyncio
import struct

import pytest
from mavsdk.asyncio.plugins.ftp import FtpAsync

from autopilot.vehicle.parameters import all_params
from tests.sitl.px4_tester import Px4Tester, run_case

pytestmark = [pytest.mark.sitl, pytest.mark.slow]
SPEED = 4.0


def decode_param_pck(f: bytes) -> tuple[int, int, dict[str, tuple[int, int, bool]]]:
    """PX4's test's decoder: (num, total, name -> (type, value bits, has default)); raises on a bad file."""
    assert len(f) >= 6
    magic, num, total = struct.unpack_from("<HHH", f)
    assert magic in (0x671B, 0x671C), hex(magic)
    out: dict[str, tuple[int, int, bool]] = {}
    prev, i = "", 6
    while i < len(f):
        if f[i] == 0:
            i += 1
            continue
        assert i + 2 <= len(f)
        ptype, has_default = f[i] & 0x0F, bool((f[i] >> 4) & 1)
        common, name_len = f[i + 1] & 0x0F, (f[i + 1] >> 4) + 1
        i += 2
        assert common <= len(prev) and common + name_len <= 16 and i + name_len + 4 <= len(f)
        name = prev[:common] + f[i:i + name_len].decode()
        i += name_len
        bits = struct.unpack_from("<I", f, i)[0]
        i += 4 + (4 if has_default else 0)
        out[name] = (ptype, bits, has_default)
        prev = name
    assert len(out) == num
    return num, total, out


def encode_one_float(name: str, value: float) -> bytes:
    body = bytes([4, (len(name) - 1) << 4]) + name.encode() + struct.pack("<f", value)
    return struct.pack("<HHH", 0x671B, 1, 6 + len(body)) + body


def _bits_float(v: float) -> int:
    return struct.unpack("<I", struct.pack("<f", v))[0]


def _bits_int(v: int) -> int:
    return struct.unpack("<I", struct.pack("<i", v))[0]


def _case(tmp):
    async def parameters_download_via_mavlink_ftp(t: Px4Tester) -> dict:
        # the reference: the conventional PARAM_VALUE stream
        every = await t.param.get_all_params()
        assert len(every.int_params) + len(every.float_params) > 100
        local = tmp / "px4_mavsdk_tests_param_ftp"
        local.mkdir()
        async for _ in FtpAsync(t.system).download("@PARAM/param.pck?withdefaults=1", str(local), True):
            pass
        data = (local / "param.pck?withdefaults=1").read_bytes()
        num, total, packed = decode_param_pck(data)
        t.check(num == total, f"num {num} != total {total}")
        compared = 0
        for p in every.int_params:
            if p.name == "_HASH_CHECK":
                continue
            assert p.name in packed, p.name
            t.check(packed[p.name][0] == 3, f"{p.name} type {packed[p.name][0]}")
            t.check(packed[p.name][1] == _bits_int(p.value), f"{p.name} value")
            compared += 1
        for p in every.float_params:
            assert p.name in packed, p.name
            t.check(packed[p.name][0] == 4, f"{p.name} type {packed[p.name][0]}")
            t.check(packed[p.name][1] == _bits_float(p.value), f"{p.name} value")
            compared += 1
        t.check(compared == len(packed), f"compared {compared}, packed {len(packed)}")
        return {"compared": compared, "bytes": len(data)}

    async def parameters_upload_via_mavlink_ftp(t: Px4Tester) -> dict:
        every = await t.param.get_all_params()
        assert every.float_params
        # PX4 takes the first float parameter and adds 1; here the first one that can take that value (the
        # trirotor's first, ALT_ACC_LIM, is limited to 1 g: the vehicle rightly refuses 1.5, tested in
        # tests/unit/autopilot/test_param_pack.py)
        limits = {d.name: d.max for d in all_params()}
        first = next(p for p in every.float_params if p.value + 1.0 <= limits[p.name])
        name, original = first.name, first.value
        updated = original + 1.0
        local = tmp / "px4_mavsdk_tests_param_ftp_up"
        local.mkdir()
        (local / "param.pck").write_bytes(encode_one_float(name, updated))
        async for _ in FtpAsync(t.system).upload(str(local / "param.pck"), "@PARAM"):
            pass
        got = await t.param.get_param_float(name)
        t.check(abs(got - updated) < 1e-5 * max(1.0, abs(updated)), f"{name} reads {got}, uploaded {updated}")
        await t.param.set_param_float(name, original)
        return {"name": name, "got": got, "updated": updated}
    return {"Parameters download via MAVLink FTP": parameters_download_via_mavlink_ftp,
            "Parameters upload via MAVLink FTP": parameters_upload_via_mavlink_ftp}


CASES = ["Parameters download via MAVLink FTP", "Parameters upload via MAVLink FTP"]


@pytest.mark.parametrize("case", CASES, ids=CASES)
def test_px4_param_ftp(sitl_factory, record_property, tmp_path, case):
    # GIVEN a fresh SITL WHEN PX4's case is run THEN its checks hold
    sitl = sitl_factory(speed=SPEED)
    out = asyncio.run(run_case(sitl, _case(tmp_path)[case], connect=True))
    sitl.stop()
    if "compared" in out:
        record_property("figure", f"{out['compared']} parameters in {out['bytes']} bytes, each bit for bit as "
                                  "PARAM_VALUE gives it")
    else:
        record_property("figure", f"{out['name']} set to {out['updated']:g} by a packed upload, read back "
                                  f"{out['got']:g}")
