"""beavis-gs: the ground station for BEAVIS, the balloon-enabled aerial vehicle."""
