"""State estimation: a Mahony complementary attitude filter with gyro-bias estimation and per-axis third-order
complementary position filters aided by delay-compensated GPS and the barometer.

:class:`Estimator` takes the typed samples of :mod:`autopilot.core.messages` (``push_imu``, ``push_mag``,
``push_baro``, ``push_gps``) and produces a :class:`~autopilot.core.messages.StateEstimate` with health flags;
:class:`EstimatorParams` holds every gain, gate and timeout. Frames: world NED (local origin at the first good
GPS fix horizontally, at the start-up barometric height vertically), body FRD, quaternion [w, x, y, z] FRD → NED.
Pure code: no I/O, no clock, no globals; never imports ``simulator``.
"""
from autopilot.estimation.estimator import Estimator, EstimatorParams

__all__ = ["Estimator", "EstimatorParams"]
