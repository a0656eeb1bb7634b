"""The vehicle link: the only place the station talks cflib (radio://, udp://, serial://): the
supervised connection, the telemetry log blocks, the vehicle's parameters and the app channel, and
the emulated vehicle started as a child process."""
