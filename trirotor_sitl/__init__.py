"""The harness: code that runs the simulator and the autopilot together (the one package that may import both).

* :mod:`trirotor_sitl.closed_loop` — the in-process closed loop: the autopilot's flight controller on the
  simulator core's true state, no sockets.
* :mod:`trirotor_sitl.inprocess` — the whole SITL in one process (simulator core + the full autopilot vehicle,
  joined through the real HIL byte codecs, no sockets, no clock; PX4 calls its version SIH).
* :mod:`trirotor_sitl.metrics` — the paper's metrics (docs/model.md) computed from a closed-loop trace.
* :mod:`trirotor_sitl.paper` — the paper reproduction (scenario sets, reference figures, claims, figures,
  report).
* :mod:`trirotor_sitl.launcher` — the ``trirotor-sitl`` console script: both processes over UDP.
* :mod:`trirotor_sitl.logs` — readers for the simulator's truth log and the autopilot's flight log.
"""
from trirotor_native.guard import check as _check_compiled

_check_compiled(__name__, __path__[0])  # the compiled in-process loop only while it matches its source
