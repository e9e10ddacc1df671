"""Component metadata end to end with MAVSDK's own ComponentMetadata plugin (the client QGroundControl's protocol
has in MAVSDK): it asks REQUEST_MESSAGE for COMPONENT_METADATA (397), downloads the GENERAL file the answer names
over MAVLink FTP, then the PARAMETER file listed there (``.xz``, inflated by MAVSDK), and hands over its JSON.
The JSON must describe the vehicle's own parameters: every declared one, with its unit, range and default.

MAVSDK keeps downloaded metadata in a cache keyed by the CRCs; the cache is pointed into the test's folder so the
files are really downloaded every run."""
from __future__ import annotations

import asyncio
import json
import time

import pytest
from mavsdk.asyncio.plugins.component_metadata import ComponentMetadataAsync
from mavsdk.plugins.component_metadata import MetadataType

from autopilot.core.params import INT32
from autopilot.mavlink import component_metadata
from autopilot.vehicle.parameters import GROUPS, all_params
from tests.sitl.px4_tester import Px4Tester, run_case

pytestmark = [pytest.mark.sitl, pytest.mark.slow]
SPEED = 4.0
AUTOPILOT_COMPID = 1
TIMEOUT_S = 60.0  # [s] wall clock for the whole download


def _case():
    async def component_metadata(t: Px4Tester) -> dict:
        plugin = ComponentMetadataAsync(t.system)
        updates: list = []

        async def collect() -> None:
            async for u in plugin.subscribe_metadata_available():
                updates.append(u)
        task = asyncio.ensure_future(collect())
        t0 = time.monotonic()
        await plugin.request_autopilot_component()
        while not any(u.type == MetadataType.ALL_COMPLETED for u in updates):
            assert time.monotonic() - t0 < TIMEOUT_S, f"no ALL_COMPLETED after {TIMEOUT_S} s: {updates}"
            await asyncio.sleep(0.1)
        wall_s = time.monotonic() - t0
        task.cancel()
        got = await plugin.get_metadata(AUTOPILOT_COMPID, MetadataType.PARAMETER)
        kinds = sorted(int(u.type) for u in updates)
        doc = json.loads(got.json_metadata)
        return {"doc": doc, "wall_s": wall_s, "kinds": kinds,
                "from_update": next(u.json_metadata for u in updates if u.type == MetadataType.PARAMETER)}
    return component_metadata


def test_mavsdk_component_metadata_gets_the_vehicles_parameter_metadata(sitl_factory, record_property,
                                                                        monkeypatch, tmp_path):
    # GIVEN a fresh SITL and MAVSDK with an empty metadata cache
    monkeypatch.setenv("HOME", str(tmp_path))  # MAVSDK's cache: $HOME/.cache/mavsdk
    monkeypatch.delenv("XDG_CACHE_HOME", raising=False)
    sitl = sitl_factory(speed=SPEED)
    # WHEN MAVSDK's ComponentMetadata plugin requests the autopilot component
    out = asyncio.run(run_case(sitl, _case(), connect=True))
    sitl.stop()
    # THEN it completes with the PARAMETER metadata (type 1 in MAVSDK's enum) and nothing it was not offered
    assert out["kinds"] == [int(MetadataType.ALL_COMPLETED), int(MetadataType.PARAMETER)], out["kinds"]
    doc = out["doc"]
    assert json.loads(out["from_update"]) == doc
    assert doc["version"] == 1
    # AND every declared parameter is described once, in order, with its type, unit, range and default
    declared = all_params()
    entries = doc["parameters"]
    assert [e["name"] for e in entries] == [d.name for d in declared]
    for d, e in zip(declared, entries):
        assert e["type"] == ("Int32" if d.type == INT32 else "Float"), e
        assert e.get("units", "") == d.unit, e
        assert (e["default"], e["min"], e["max"]) == (d.default, d.min, d.max), e
        assert e["shortDesc"] and d.description.startswith(e["shortDesc"]), e
    # AND MAVSDK decoded the message's file_crc and the GENERAL file's fileCrc as sent: its cache is keyed by them
    meta = component_metadata.build([(title, defs) for title, _, defs in GROUPS], AUTOPILOT_COMPID)
    (listed,) = json.loads(meta.files[component_metadata.GENERAL_FILE])["metadataTypes"]
    cached = {p.name for p in (tmp_path / ".cache" / "mavsdk" / "component_metadata").glob("*.cache")}
    assert cached == {f"compid-001_crc-{meta.crc:08x}_type-00_trans-0.cache",
                      f"compid-001_crc-{listed['fileCrc']:08x}_type-01_trans-0.cache"}, cached
    with_units = sum(1 for e in entries if e.get("units"))
    record_property("figure", f"{len(entries)} parameters ({with_units} with units) from MAVSDK's "
                              f"ComponentMetadata plugin in {out['wall_s']:.1f} s wall clock at speed {SPEED:g}")
