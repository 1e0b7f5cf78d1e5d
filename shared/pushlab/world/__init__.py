"""The simulated plant: the MuJoCo world of the biped and the ball (``physics``), push delivery
(``push_delivery``) of the one push type (``pushes``), measurement (``measurement``) and support
polygons (``support``)."""
