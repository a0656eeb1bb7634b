"""The vehicle side: the simulated BEAVIS (physics, motors, battery, sensors, wind) and, later, the
emulated firmware that serves it over CRTP. Never imports the ground station."""
