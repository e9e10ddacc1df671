"""Trirotor autopilot: estimator, hybrid NDO-PID flight control, allocation, commander and MAVLink links.

Pure algorithm code (``control``, and later ``estimation``, ``commander``, protocol state machines) does no I/O,
reads no clock and keeps no globals; thin I/O shells wrap it. Frames: world NED, body FRD; quaternions Hamilton
``[w, x, y, z]``; SI units unless a suffix says otherwise. This package never imports from ``simulator``.
"""
