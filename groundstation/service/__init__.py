"""The running station: the flight session in a process of its own, the REST API and the browser UI."""
