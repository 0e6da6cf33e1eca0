"""Digital twin driver: scenarios, MuJoCo–DEM coupling, MISTRAL checks, recordings and sweeps."""
