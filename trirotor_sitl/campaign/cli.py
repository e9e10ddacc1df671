"""``trirotor-campaign SPEC``: a grid or Monte Carlo campaign of scripted flights on Dask (docs/testing.md).

Local by default (a dask.distributed LocalCluster, one single-threaded worker process per core: each flight's
two processes share that core); ``--scheduler tcp://HOST:PORT`` sends the same runs to a Dask cluster whose
workers have trirotor-sitl installed. Results go to ``<out>/results.csv`` one row per finished run, flushed as
each arrives, so a crash loses no finished run; a run whose worker dies is retried by Dask (``--retries``), and
a campaign started again on the same folder skips the runs it already has (``--fresh`` starts over). The end
prints a summary (success rate and hover error per factor level, flights per core-hour) and writes
``summary.png``. ``--against DIR|REV`` then flies the first runs again, alternately with this code and with
another version (a checkout folder or a git revision), and prints both throughputs side by side
(``trirotor_sitl/campaign/compare.py``; also written to ``side_by_side.json``).
"""
from __future__ import annotations

import contextlib
import csv
import json
import logging
import math
import os
import sys
import time
from collections.abc import Callable
from pathlib import Path

from trirotor_native.build import summary as native_summary
from trirotor_sitl.campaign.compare import MISSION_S, flights_per_core_hour
from trirotor_sitl.campaign.spec import Campaign, Run, SpecError, build, load_spec
from trirotor_sitl.checkout import CheckoutError, other_code
from trirotor_sitl.options import Parser, help_text

log = logging.getLogger(__name__)

SCHEDULER_TIMEOUT_S = 10.0
METRICS = ("status", "ok", "settle_s", "alt_rms_m", "alt_max_err_m", "hold_radius_m", "drift_m", "xt_rms_m",
           "xt_max_m", "mission_s", "max_tilt_deg", "saturation", "failsafes", "first_failsafe", "crashed", "wall_s",
           "sim_s", "error")


def columns(camp: Campaign) -> list[str]:
    first = camp.runs[0]
    return ["run_id", "seed", "mode", *first.factors, *METRICS]


def read_results(path: Path) -> list[dict]:
    if not path.exists():
        return []
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


class ResultsFile:
    """``results.csv``: a header once, then one row per result, flushed and fsynced as it comes."""

    def __init__(self, path: Path, cols: list[str]) -> None:
        fresh = not path.exists() or path.stat().st_size == 0
        self._f = open(path, "a", newline="")
        self._w = csv.DictWriter(self._f, fieldnames=cols, extrasaction="ignore")
        if fresh:
            self._w.writeheader()
            self._f.flush()

    def add(self, row: dict) -> None:
        self._w.writerow(row)
        self._f.flush()
        os.fsync(self._f.fileno())

    def close(self) -> None:
        self._f.close()


def _client(scheduler: str, workers: int):
    """(client, cluster or None); SystemExit with a clear message when a scheduler does not answer."""
    try:
        from dask.distributed import Client, LocalCluster
    except ImportError:
        raise SystemExit("trirotor-campaign needs dask.distributed: pip install 'trirotor-sitl[campaign]'") from None
    if scheduler:
        try:
            return Client(scheduler, timeout=f"{SCHEDULER_TIMEOUT_S:g}s"), None
        except (OSError, TimeoutError) as e:
            raise SystemExit(f"trirotor-campaign: scheduler {scheduler} did not answer within "
                             f"{SCHEDULER_TIMEOUT_S:g} s: {e}") from None
    cluster = LocalCluster(n_workers=workers, threads_per_worker=1, processes=True, dashboard_address=None,
                           silence_logs=logging.WARNING)
    return Client(cluster), cluster


def run_campaign(camp: Campaign, out: Path, *, scheduler: str = "", workers: int = 0, retries: int = 2,
                 fresh: bool = False, progress: bool = True,
                 on_result: Callable[[dict, int], None] | None = None) -> list[dict]:
    """Run every run of ``camp`` not yet in ``out/results.csv``; every row of the file at the end."""
    from dask.distributed import as_completed

    from trirotor_sitl.campaign.flights import run_one
    out.mkdir(parents=True, exist_ok=True)
    path = out / "results.csv"
    if fresh and path.exists():
        path.unlink()
    done = {r["run_id"] for r in read_results(path)}
    todo: list[Run] = [r for r in camp.runs if r.run_id not in done]
    total = len(camp.runs)
    if progress:
        print(f"trirotor-campaign {camp.name}: {total} runs ({camp.mode}), {len(done)} already done, "
              f"{len(todo)} to fly", file=sys.stderr, flush=True)
    if not todo:
        return read_results(path)
    results = ResultsFile(path, columns(camp))
    client, cluster = _client(scheduler, workers or os.cpu_count() or 1)
    t0 = time.monotonic()
    counts = {"ok": 0, "failed": 0, "error": 0}
    try:
        runs_dir = str((out / "runs").resolve())
        futures = client.map(run_one, todo, root=runs_dir, pure=False, retries=retries,
                             key=[f"flight-{r.run_id}" for r in todo])
        by_key = {f.key: r for f, r in zip(futures, todo)}
        for n, fut in enumerate(as_completed(futures), 1):
            try:
                row = fut.result()
            except Exception as e:  # noqa: BLE001 - the task failed on every try (a worker killed each time)
                r = by_key[fut.key]
                row = {"run_id": r.run_id, "seed": r.seed, "mode": r.mode, **r.factors, "status": "error",
                       "ok": False, "error": f"{type(e).__name__}: {e}"}
            results.add(row)
            counts[row.get("status", "error") if row.get("status") in counts else "error"] += 1
            if on_result is not None:
                on_result(row, n)
            if progress:
                el = time.monotonic() - t0
                print(f"\r[{len(done) + n}/{total}] ok {counts['ok']} failed {counts['failed']} error "
                      f"{counts['error']}  {el:.0f} s, ~{el / n * (len(todo) - n):.0f} s left   ",
                      end="", file=sys.stderr, flush=True)
        if progress:
            print(file=sys.stderr)
    finally:
        results.close()
        client.close()
        if cluster is not None:
            cluster.close()
    return read_results(path)


def _f(x) -> float:
    try:
        return float(x)
    except (TypeError, ValueError):
        return math.nan


def summarize(camp: Campaign, rows: list[dict]) -> str:
    """Success rate and median hover error per level of each varied factor; throughput."""
    import numpy as np
    lines = [f"campaign {camp.name}: {len(rows)} of {len(camp.runs)} runs have results"]
    ok = [r for r in rows if r.get("ok") in ("True", True)]
    mission = bool(camp.runs) and "mission" in camp.runs[0].flight
    key, label = ("xt_rms_m", "cross-track RMS") if mission else ("alt_rms_m", "alt RMS")

    def med(rs: list[dict], k: str) -> float:
        v = [_f(r.get(k)) for r in rs]
        return float(np.nanmedian(v)) if any(math.isfinite(x) for x in v) else math.nan

    second = ("mission time median", med(rows, "mission_s"), "s") if mission else \
        ("hold radius median", med(rows, "hold_radius_m"), "m")
    lines.append(f"  success {len(ok)}/{len(rows)}; {label} median {med(rows, key):.3f} m, {second[0]} "
                 f"{second[1]:.3f} {second[2]}")
    for k in camp.varied:
        levels = sorted({r[k] for r in rows}, key=lambda v: (_f(v), v))
        lines.append(f"  by {k}:")
        for v in levels:
            rs = [r for r in rows if r[k] == v]
            good = sum(r.get("ok") in ("True", True) for r in rs)
            lines.append(f"    {v:>10}: success {good}/{len(rs)}, {label} median {med(rs, key):.3f} m, max tilt "
                         f"median {med(rs, 'max_tilt_deg'):.1f} deg")
    walls = [_f(r.get("wall_s")) for r in rows]
    sims = [_f(r.get("sim_s")) for r in rows]
    pairs = [(w, s) for w, s in zip(walls, sims) if math.isfinite(w) and math.isfinite(s) and w > 0]
    if pairs:
        rtf = sum(s for _, s in pairs) / sum(w for w, _ in pairs)
        lines.append(f"  throughput: {rtf:.1f}x real time per flight (launch included), i.e. "
                     f"{flights_per_core_hour(rtf):.0f} flights of {MISSION_S:.0f} s per core-hour ({camp.mode}; "
                     f"this checkout: {native_summary()})")
    return "\n".join(lines)


def plot_summary(camp: Campaign, rows: list[dict], path: Path) -> None:
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
    factors = camp.varied[:3]
    fig, axes = plt.subplots(1, 1 + len(factors), figsize=(4.5 * (1 + len(factors)), 3.8), squeeze=False,
                             layout="constrained")
    mission = bool(camp.runs) and "mission" in camp.runs[0].flight
    err = np.array([_f(r.get("xt_rms_m" if mission else "alt_rms_m")) for r in rows])
    ax = axes[0, 0]
    ax.hist(err[np.isfinite(err)] * 100, bins=20, color="C0")
    ax.set_xlabel("cross-track error RMS on the legs [cm] (truth)" if mission else
                  "hover altitude error RMS [cm] (truth)")
    ax.set_ylabel("runs")
    ax.set_title(f"{camp.name}: {len(rows)} runs")
    for ax, k in zip(axes[0, 1:], factors):
        levels = sorted({r[k] for r in rows}, key=lambda v: (_f(v), v))
        rate = [np.mean([r.get("ok") in ("True", True) for r in rows if r[k] == v]) for v in levels]
        ax.bar(range(len(levels)), [100 * x for x in rate], color="C2")
        ax.set_xticks(range(len(levels)), [str(v)[:8] for v in levels], rotation=30)
        ax.set_ylim(0, 105)
        ax.set_xlabel(k)
        ax.set_ylabel("success [%]")
    fig.savefig(path, dpi=90)
    plt.close(fig)


def main(argv: list[str] | None = None) -> int:
    p = Parser(prog="trirotor-campaign", description=help_text(__doc__)[0])
    p.add_argument("spec", type=Path, help="The campaign spec, JSON or TOML.")
    p.add_argument("--out", type=Path, default=None, metavar="DIR",
                   help="Results folder (default: out/campaigns/<name>).")
    p.add_argument("--scheduler", default="", metavar="URL",
                   help="A Dask scheduler, tcp://HOST:PORT (default: a local cluster).")
    p.add_argument("--workers", type=int, default=0, metavar="N", help="Local workers (default: one per core).")
    p.add_argument("--retries", type=int, default=2, metavar="N",
                   help="Tries again for a run whose worker died (default: 2).")
    p.add_argument("--fresh", action="store_true", help="Start over instead of resuming (default: resume).")
    p.add_argument("--dry-run", action="store_true", help="Validate the spec and print the number of runs.")
    p.add_argument("--against", default="", metavar="DIR|REV",
                   help="Also fly the first runs with another version (a checkout or a git revision) and print "
                        "both throughputs side by side (default: none).")
    p.add_argument("--against-runs", type=int, default=3, metavar="N",
                   help="Runs flown by each version for --against (default: 3).")
    a = p.parse_args(argv)
    try:
        camp = build(load_spec(a.spec), a.spec.parent)
    except (SpecError, OSError) as e:
        print(f"trirotor-campaign: {a.spec}: {e}", file=sys.stderr)
        return 2
    if a.workers < 0 or a.retries < 0 or a.against_runs < 1:
        print("trirotor-campaign: --workers and --retries must be >= 0, --against-runs >= 1", file=sys.stderr)
        return 2
    if a.dry_run:
        print(f"{camp.name}: {len(camp.runs)} runs ({camp.mode}); varied: {', '.join(camp.varied) or 'nothing'}")
        return 0
    out = a.out or Path("out") / "campaigns" / camp.name
    with contextlib.ExitStack() as stack:
        other = None
        if a.against:  # checked out before anything flies: a bad name fails at once
            try:
                other = stack.enter_context(other_code(a.against))
            except CheckoutError as e:
                print(f"trirotor-campaign: --against: {e}", file=sys.stderr)
                return 2
        rows = run_campaign(camp, out, scheduler=a.scheduler, workers=a.workers, retries=a.retries,
                            fresh=a.fresh)
        print(summarize(camp, rows))
        plot_summary(camp, rows, out / "summary.png")
        print(f"results {out / 'results.csv'}, plot {out / 'summary.png'}")
        if other is not None:
            from trirotor_sitl.campaign.compare import format_side_by_side, side_by_side
            print(f"flying {min(a.against_runs, len(camp.runs))} runs with each version for the side by side ...",
                  file=sys.stderr, flush=True)
            try:
                sbs = side_by_side(camp, other, a.against_runs)
            except RuntimeError as e:
                print(f"trirotor-campaign: --against: {e}", file=sys.stderr)
                return 1
            sbs["other_code"] = a.against
            print(format_side_by_side(sbs))
            (out / "side_by_side.json").write_text(json.dumps(sbs, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
