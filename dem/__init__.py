"""Numba discrete-element solver: Hertz–Mindlin spheres, EPSD2 rolling resistance, moving meshes."""
