"""Flight tasks (pure): one per way of flying (PX4's flight-task library). Each turns the vehicle's state and its
inputs into a FlightSetpoint every control cycle; the navigator picks the task for the mode."""
