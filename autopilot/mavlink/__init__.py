"""MAVLink side of the autopilot (pure protocol modules unless noted): the HIL codec, the simulator peer lock, the
command, parameter and telemetry protocols, offboard decoding, STATUSTEXT, identity and modes, signing, and the
GCS links (``gcs``, the I/O shell over ``mavwire`` transports). docs/mavlink.md describes what it speaks."""
