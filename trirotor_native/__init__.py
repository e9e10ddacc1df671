"""Optional compiled (mypyc) builds of the per-step modules: ``trirotor-native build`` makes them,
:mod:`trirotor_native.guard` uses them only while they match their sources (docs/performance.md §1)."""
