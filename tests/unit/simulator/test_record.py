"""The simulator's per-step samples keep a NamedTuple's value semantics on a plain class
(GIVEN / WHEN / THEN)."""
from __future__ import annotations

import copy
import pickle

from simulator.core import SensorFrame
from simulator.sensors import BaroSample, ImuSample, MagSample


def test_samples_compare_hash_print_and_copy_by_value():
    # GIVEN two IMU samples built from equal values and one that differs in one field
    a = ImuSample(4000, (0.1, 0.2, -9.8), (0.0, 0.01, 0.0))
    b = ImuSample(4000, (0.1, 0.2, -9.8), (0.0, 0.01, 0.0))
    c = ImuSample(4000, (0.1, 0.2, -9.8), (0.0, 0.02, 0.0))
    # THEN equality and hashing go by the field values, never by identity, and a sample is not a tuple
    assert a == b and hash(a) == hash(b) and a != c and not (a == c)
    assert a != (4000, (0.1, 0.2, -9.8), (0.0, 0.01, 0.0))
    # AND samples of different classes with the same values are different
    assert MagSample(1, (0.2, 0.0, 0.4)) != BaroSample(1, 0.2, 0.0, 0.4)
    # AND repr names every field, copies and pickles are equal values
    assert repr(a) == "ImuSample(time_us=4000, accel_frd=(0.1, 0.2, -9.8), gyro_frd=(0.0, 0.01, 0.0))"
    frame = SensorFrame(a, MagSample(4000, (0.2, 0.0, 0.4)), None, None)
    for dup in (copy.deepcopy(frame), pickle.loads(pickle.dumps(frame))):
        assert dup == frame and dup is not frame and dup.imu == a
    # AND a frame that differs only in a nested sample differs
    assert SensorFrame(c, frame.mag, None, None) != frame
