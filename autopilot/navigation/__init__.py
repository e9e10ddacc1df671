"""Navigation (pure): plans (mission, fence, rally) and their validation, the geofence, smooth trajectories, and
the flight tasks of the autonomous modes (PX4's navigator and flight-task library)."""
