"""Commander (pure): arming, the flight mode and what each mode requires, the failsafe policy and engine, pre-arm
checks, the land detector, the ground service (motor tests, calibrations) and scripted flights. The flight tasks
that fly each mode are the navigator's (``autopilot/navigation``)."""
