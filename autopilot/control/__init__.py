"""Flight-control library (pure): vehicle model, allocation, PID, NDO, attitude/altitude/position laws."""
