"""TabletDEM's bundled DEM engine (Numba): spheres, EEPA, friction, rolling resistance, walls."""

__version__ = "0.1.0"
