"""``trirotor-sim``: the command line of the simulator process, its start and stop."""
from __future__ import annotations

import argparse
import gc
import json
import logging
import os
import signal

from simulator.app.simulation import Simulation
from simulator.dynamics import PHYSICS_DT_US
from simulator.environment import DisturbanceMode

log = logging.getLogger("simulator")


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="trirotor-sim", description="Trirotor 6-DOF simulator speaking HIL MAVLink")
    p.add_argument("--connect", default="udpout:127.0.0.1:14560", help="link to the autopilot (connection string)")
    p.add_argument("--airframe", default="table1")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--speed-factor", type=float, default=1.0, help="sim seconds per wall second; 0 = max")
    p.add_argument("--no-lockstep", action="store_true",
                   help="free-running real time: the step never waits for the autopilot beyond its end")
    p.add_argument("--rate", type=float, default=250.0, help="HIL_SENSOR rate [Hz]")
    p.add_argument("--physics-rate", type=float, default=1e6 / PHYSICS_DT_US,
                   help="RK4 rate [Hz] (default one step per 4 ms, see simulator/dynamics.py); "
                        "a whole multiple of --rate")
    p.add_argument("--truth-rate", type=float, default=50.0, help="HIL_STATE_QUATERNION and truth log rate [Hz]")
    p.add_argument("--duration", type=float, default=0.0, help="simulated seconds to run; 0 = until stopped")
    p.add_argument("--end-after-landed", type=float, default=0.0, metavar="S",
                   help="end the run S simulated seconds after the vehicle, armed before, is disarmed on the ground "
                        "(a scripted flight that has landed); 0 = off")
    p.add_argument("--disturbance", choices=[m.value for m in DisturbanceMode], default="off")
    p.add_argument("--wind", default="0,0,0", help="steady wind N,E,D [m/s]")
    p.add_argument("--gust", type=float, default=0.0, help="gust standard deviation [m/s] (horizontal; half vertical)")
    p.add_argument("--drag", type=float, default=0.3, help="linear drag coefficient [N s/m] (couples the wind in)")
    p.add_argument("--no-noise", action="store_true", help="ideal sensors")
    p.add_argument("--noise-scale", type=float, default=1.0, help="every sensor noise and bias magnitude times this")
    p.add_argument("--mass-scale", type=float, default=1.0, help="the plant's mass times this (a model error: the "
                   "autopilot's model is unchanged)")
    p.add_argument("--inertia-scale", type=float, default=1.0, help="the plant's principal inertias times this")
    p.add_argument("--battery-soc", type=float, default=1.0, help="initial battery state of charge (0..1)")
    p.add_argument("--fault", action="append", default=[], metavar="UNIT:TYPE[:N]@T",
                   help="inject a fault at simulated time T [s], e.g. motor:off:1@12 (see simulator/faults.py)")
    p.add_argument("--hil-loss", type=float, default=0.0,
                   help="share of HIL traffic dropped: each message sent, each datagram received")
    p.add_argument("--log-dir", default="", help="write truth.csv here")
    p.add_argument("--stats-file", default="", help="write exchange statistics as JSON here at exit")
    p.add_argument("--lockstep-timeout-ms", type=float, default=20.0)
    p.add_argument("--max-resends", type=int, default=5)
    p.add_argument("--cpu", type=int, default=-1, help="pin to this CPU (docs/performance.md §4)")
    p.add_argument("--clock-file", default="", help="keep the simulated time [µs, int64 little-endian] in this "
                   "8-byte file, updated every step (memory-mapped: tests wait on simulated time)")
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s sim %(levelname)s %(message)s")
    if args.cpu >= 0:
        os.sched_setaffinity(0, {args.cpu})
    sim = Simulation(args)

    def _stop(signum, frame) -> None:  # noqa: ARG001
        sim.stop = True

    def _reset(signum, frame) -> None:  # noqa: ARG001
        sim.reset_requested = True

    signal.signal(signal.SIGTERM, _stop)
    signal.signal(signal.SIGINT, _stop)
    signal.signal(signal.SIGUSR1, _reset)
    # Keep the garbage collector out of the loop's deadlines: freeze what start-up allocated and collect rarely
    # (the loop allocates few cyclic objects; young-generation passes every 700 allocations cost ~0.1-1 ms).
    gc.collect()
    gc.freeze()
    gc.set_threshold(50_000, 50, 100)
    log.info("simulator: airframe %s, seed %d, %s, speed factor %g, link %s", args.airframe, args.seed,
             "free-running" if args.no_lockstep else "lockstep", args.speed_factor, args.connect)
    try:
        sim.run()
    finally:
        sim.close()
    log.info("simulator stopped at t=%.3f s: %s", sim.core.time_us * 1e-6, json.dumps(sim.stats))
    return 0


