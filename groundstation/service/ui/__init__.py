"""The browser UI: viser behind the API at the station's one URL, the 3D scene and the panes."""
