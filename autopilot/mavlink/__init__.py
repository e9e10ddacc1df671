"""MAVLink side of the autopilot: the pure HIL codec and the transports behind connection strings."""
