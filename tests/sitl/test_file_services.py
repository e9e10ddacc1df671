"""Logs and files off the vehicle with real MAVSDK (LogFiles and Ftp plugins) against the real processes (GIVEN /
WHEN / THEN): a log downloads byte-identical, the data folder lists, and nothing outside it can be read."""
from __future__ import annotations

import asyncio
import os
from pathlib import Path

import pytest

from ground.common import connect

pytestmark = [pytest.mark.sitl, pytest.mark.slow]


async def _files(url: str, out_dir: Path) -> dict:
    from mavsdk.asyncio.plugins.ftp import FtpAsync
    from mavsdk.asyncio.plugins.log_files import LogFilesAsync
    mavsdk, system = await connect(url, timeout_s=20.0)
    try:
        r: dict = {}
        logs = LogFilesAsync(system)
        entries = await logs.get_entries()
        r["entries"] = entries
        target = max(entries, key=lambda e: e.size_bytes)
        path = out_dir / "downloaded.ulg"
        async for _result, _progress in logs.download_log_file(target, str(path)):
            pass  # NEXT with the progress, then SUCCESS (a failure raises)
        r["downloaded"] = path.read_bytes()
        ftp = FtpAsync(system)
        r["root"] = await ftp.list_directory("/")
        try:
            async for _ in ftp.download("../secret.txt", str(out_dir), False):
                pass
            r["escape"] = "downloaded"
        except Exception as e:  # mavsdk raises FtpError with the result
            r["escape"] = str(e)
        got = out_dir / "ftp"
        got.mkdir()
        async for _ in ftp.download("/params.json", str(got), True):  # a burst read of a file in the root
            pass
        r["params"] = (got / "params.json").read_text()
        return r
    finally:
        mavsdk.destroy()


def test_mavsdk_downloads_a_log_and_ftp_stays_inside_the_data_folder(sitl_factory, tmp_path):
    # GIVEN the SITL with a 300 kB log in its data folder and a secret file next to (outside) that folder
    sitl = sitl_factory()
    data = sitl.log_dir.parent
    log = data / "log" / "2026-12-15" / "04_00_00.ulg"
    log.parent.mkdir(parents=True, exist_ok=True)
    payload = os.urandom(300_000)
    log.write_bytes(payload)
    (data.parent / "secret.txt").write_text("not yours")
    (data / "params.json").write_text('{"MPC_XY_CRUISE": 6.0}\n')  # what the vehicle persists, as a file to fetch
    out = tmp_path / "got"
    out.mkdir()
    # WHEN MAVSDK lists and downloads logs, lists the FTP root and asks for a file outside it
    r = asyncio.run(asyncio.wait_for(_files(sitl.api_url, out), 120.0))
    # THEN the log is listed with its exact size and arrives byte-identical
    assert any(e.size_bytes == len(payload) for e in r["entries"]), r["entries"]
    assert r["downloaded"] == payload
    # AND the FTP root lists the data folder (the log folder in it)
    names = {e.name for e in r["root"].entries}
    assert {"log", "params.json"} <= names, r["root"]
    # AND a path out of the root is refused, never served
    assert r["escape"].startswith("FILE_PROTECTED"), r["escape"]
    local = out / "secret.txt"  # (MAVSDK creates the local file before it asks; it must stay empty)
    assert not local.exists() or "not yours" not in local.read_text()
    # AND a file in the root comes whole by a burst read
    assert r["params"] == (data / "params.json").read_text()
