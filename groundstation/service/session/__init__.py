"""The live flight session: its states and their transitions, the failsafes, the battery and duty
meters, the 100 Hz control loop, the session's commands, and the flight process that runs them
apart from the web server."""
