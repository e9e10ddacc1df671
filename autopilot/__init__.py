"""Trirotor autopilot: estimator, hybrid NDO-PID flight control, allocation, commander and MAVLink links.

Pure algorithm code (``core``, ``control``, ``estimation``, ``commander``, ``vehicle`` and the protocol modules of
``mavlink``) does no I/O, reads no clock and keeps no globals; thin I/O shells (``app``, ``flightlog``,
``paramfile``, ``mavlink.gcs``) wrap it (docs/architecture.md). Frames: world NED, body FRD; quaternions Hamilton
``[w, x, y, z]``; SI units unless a suffix says otherwise. This package never imports from ``simulator``.
"""
