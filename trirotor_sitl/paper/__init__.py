"""The paper reproduction: scenario sets and reference figures (``spec``), the claims' verdicts (``claims``), the
figures (``figures``), and the run with its report (``reproduce``; front end ``scripts/reproduce_paper.py``)."""
import time

#: [s] ``time.perf_counter()`` when this package was first imported: where the reproduction's "total wall time"
#: starts (the imports of numpy, the simulator and the autopilot included; a front end imports it first).
T_IMPORT: float = time.perf_counter()
