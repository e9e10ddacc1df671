"""Trirotor simulator: 6-DOF physics, actuators, environment and sensors (pure core) plus its MAVLink shell.

The pure core (everything but the ``app/`` folder, the process shell: its loop, command line, HIL link and truth
logs) does no I/O, reads no clock and keeps no globals. Frames: world NED, body FRD. Quaternions Hamilton, scalar first ``[w, x, y, z]``. SI units unless a
suffix says otherwise. This package never imports from ``autopilot``: the two share only the MAVLink wire.
"""
from trirotor_native.guard import check as _check_compiled

_check_compiled(__name__, __path__[0])  # compiled modules only while they match their sources
