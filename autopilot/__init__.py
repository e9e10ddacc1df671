"""Trirotor autopilot: estimator, hybrid NDO-PID flight control, allocation, commander and MAVLink links.

Pure algorithm code (``core``, ``control``, ``estimation``, ``commander``, ``navigation``, ``vehicle`` and the
protocol modules of ``mavlink``) does no I/O, reads no clock and keeps no globals; the I/O shells are folders of
their own — ``app`` (the process, its links, its loop), ``storage`` (parameter, plan, FTP and log files) and
``logger`` (the flight logs) — and wrap it (docs/architecture.md §2). Frames: world NED, body FRD; quaternions Hamilton
``[w, x, y, z]``; SI units unless a suffix says otherwise. This package never imports from ``simulator``.
"""
from trirotor_native.guard import check as _check_compiled

_check_compiled(__name__, __path__[0])  # compiled modules only while they match their sources
