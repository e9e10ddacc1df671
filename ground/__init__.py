"""Ground side: MAVSDK ground-station scripts (takeoff/hover/land, offboard, the demo) and their helpers. They talk
to the vehicle only over MAVLink, exactly as they would to a PX4 vehicle; the SITL launcher is trirotor_sitl."""
