"""The autopilot process (I/O shell): command line, links, the loop."""
