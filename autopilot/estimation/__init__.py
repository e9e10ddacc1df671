"""State estimation: a Mahony complementary attitude filter with gyro-bias estimation and per-axis third-order
complementary position filters aided by delay-compensated GPS and the barometer.

:class:`Estimator` takes the typed samples of :mod:`autopilot.core.cycle` and :mod:`autopilot.core.topics`
(``push_imu``, ``push_mag``, ``push_baro``, ``push_gps``) and produces a
:class:`~autopilot.core.cycle.VehicleEstimate` with health flags;
:class:`EstimatorParams` holds every gain, gate and timeout. Frames: world NED (local origin at the first good
GPS fix horizontally, at the start-up barometric height vertically), body FRD, quaternion [w, x, y, z] FRD → NED.
Pure code: no I/O, no clock, no globals; never imports ``simulator``.

Layout (Crazyflie's ``kalman_core`` + ``mm_*.c``): ``core.py`` owns the state (``attitude.py`` the attitude and gyro
bias, ``position.py`` the position filters), one fusion model per sensor (``fuse_imu.py``, ``fuse_mag.py``,
``fuse_baro.py``, ``fuse_gps.py``) reads and corrects it, ``health.py`` turns freshness and residuals into flags,
``estimator.py`` puts them behind the push / estimate API, ``registry.py`` lists the estimators by name
(:data:`ESTIMATORS`, :func:`make_estimator`); ``params.py`` and ``geomag.py`` (declination) complete it.
"""
from autopilot.estimation.estimator import Estimator, EstimatorParams
from autopilot.estimation.registry import ESTIMATORS, make_estimator

__all__ = ["ESTIMATORS", "Estimator", "EstimatorParams", "make_estimator"]
