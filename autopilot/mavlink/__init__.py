"""MAVLink side of the autopilot (pure protocol modules unless noted): the HIL codec, the simulator peer lock, the
command, parameter and telemetry protocols, offboard decoding, STATUSTEXT, identity and modes, signing, the file
and log-download protocols. The links themselves are the process shell's (``autopilot/app/gcs_link.py``).
docs/mavlink.md describes what it speaks."""
