"""The pure core: the bus, the flight core, missions, the survey's maps, people tracking, the
session's state table, and what a session is started with. No sockets, no processes, no files
but those it is handed."""
