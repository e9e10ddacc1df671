"""The simulator process (I/O shell): command line, the HIL link, the loop, truth logs."""
