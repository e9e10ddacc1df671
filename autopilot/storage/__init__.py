"""The vehicle's files (I/O shells): parameters, plans, the MAVLink FTP root and the log store."""
