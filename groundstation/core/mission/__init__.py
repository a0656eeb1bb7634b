"""Missions: the file format and its validation (`model`), the on-disk store, the executor that flies
one, and the pre-flight energy estimate. Pure computation and files: no link, no web server."""
