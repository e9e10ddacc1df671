"""Ground side: MAVSDK ground-station scripts, their helpers, and the SITL launcher (spawns both processes)."""
