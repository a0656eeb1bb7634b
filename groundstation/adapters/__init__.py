"""The station's doors to the outside world: the vehicle's link (cflib, the emulated vehicle, the
camera's stream) and the flight logs (MCAP)."""
