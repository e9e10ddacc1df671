"""The vehicle: the pure composition of estimator, commander, navigator and flight controller, its requests,
its parameter table and the snapshot telemetry reads (docs/architecture.md §3)."""
from autopilot.vehicle.vehicle import Vehicle

__all__ = ["Vehicle"]
