"""Flight tasks (pure): one per way of flying (PX4's flight-task library). Each turns the vehicle's state and its
inputs into a FlightSetpoint every control cycle; the navigator makes the task of the mode from its table
(``navigator.TASKS``). The contract every task keeps is in ``base.py``; README.md says how to add one."""
