"""The flight logs (PX4's src/modules/logger): the CSV flight log, the telemetry log and the ULog recorder
(I/O shells, writer threads) with the pure ULog topic builders they record."""
