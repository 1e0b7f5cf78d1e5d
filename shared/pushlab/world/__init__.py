"""The simulated plant: the MuJoCo world of the biped and the ball, pushes, sensing and measurement."""
