"""Sensor models (IMU, magnetometer, barometer, GPS) with Gazebo Classic noise models (docs/model.md §7).

Pure: each sensor draws from the ``numpy.random.Generator`` it is given and reads no clock.
"""
from simulator.sensors.baro import Barometer, BaroNoise, BaroSample
from simulator.sensors.gps import Gps, GpsNoise, GpsSample
from simulator.sensors.imu import Imu, ImuNoise, ImuSample
from simulator.sensors.mag import Magnetometer, MagNoise, MagSample

__all__ = ["Barometer", "BaroNoise", "BaroSample", "Gps", "GpsNoise", "GpsSample", "Imu", "ImuNoise",
           "ImuSample", "Magnetometer", "MagNoise", "MagSample"]
