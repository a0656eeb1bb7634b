"""The survey's products: the thermal map, the height map, the roofs found in it and their figures."""
