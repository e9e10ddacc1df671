"""Campaigns of scripted flights over seeds, wind, disturbances, model errors, noise, faults and controllers."""
