"""Commander (pure): arming, flight modes as a transition table, takeoff / hold / land tasks, land detector."""
