"""Pre-arm checks (pure): each failed check gives a reason a pilot can act on (PX4 HealthAndArmingChecks style)."""
# trirotor-native: compile  (the per-step path: compiled with mypyc, docs/performance.md)
from __future__ import annotations

from autopilot.core.cycle import VehicleEstimate
from autopilot.core.topics import BatteryState


def prearm_failures(est: VehicleEstimate | None, battery: BatteryState | None, now_us: int, *, bat_min: float,
                    require_gps: bool, crashed: bool, battery_timeout_us: int = 2_000_000) -> list[str]:
    """Reasons arming must be refused now (empty: may arm)."""
    out: list[str] = []
    if est is None:
        return ["no sensor data yet (waiting for IMU, magnetometer, barometer and a first GPS fix)"]
    h = est.health
    if not h.imu_ok:
        out.append("accel/gyro data missing or stale")
    if not h.mag_ok:
        out.append("magnetometer data missing or stale")
    if not h.baro_ok:
        out.append("barometer data missing or stale")
    if not h.attitude_ok:
        out.append("attitude estimate not converged")
    if not h.height_ok:
        out.append("height estimate not valid")
    if require_gps and not (h.gps_ok and h.position_ok):
        out.append("no 3D GPS fix / position estimate not valid")
    if battery is None or now_us - battery.time_us > battery_timeout_us:
        out.append("battery state unknown")
    elif battery.remaining < bat_min:
        out.append(f"battery low: {100 * battery.remaining:.0f}% < {100 * bat_min:.0f}%")
    if crashed:
        out.append("crash detected: reboot required")
    return out
