"""Time MISTRAL envelope sweeps over the table 2.5 ranges (Enceladus, 3 and 4 legs); prints seconds."""

import time
from pathlib import Path

import numpy as np

from dem.schema import load_yaml_file
from twin.mistral import analyse
from twin.mistral_config import load_scenario, to_inputs

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"


def best_of(repeats: int, inputs) -> float:
    """Fastest of `repeats` full analyses of the grid `inputs`, in seconds."""
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        analyse(inputs)
        times.append(time.perf_counter() - start)
    return min(times)


def main() -> None:
    for legs in (3, 4):
        base = to_inputs(
            load_scenario(load_yaml_file(SCENARIOS / f"mistral_enceladus_{legs}leg.yaml"))
        )
        slope = np.linspace(0.0, -20.0, 50)[:, None]
        mu = np.linspace(0.5, 1.0, 50)[None, :]
        grid = base.replace(gamma_g_deg=slope, footpad_mu=mu)
        seconds = best_of(5, grid)
        print(f"{legs} legs, slope x mu 50 x 50 (m = 500 kg, P_x = 2 m): {seconds * 1e3:.2f} ms")
        full = base.replace(
            gamma_g_deg=np.linspace(0.0, -20.0, 50).reshape(-1, 1, 1, 1),
            footpad_mu=np.linspace(0.5, 1.0, 50).reshape(1, -1, 1, 1),
            mass_kg=np.linspace(300.0, 500.0, 10).reshape(1, 1, -1, 1),
            spot_x_m=np.linspace(2.0, 6.0, 10).reshape(1, 1, 1, -1),
        )
        seconds = best_of(2, full)
        print(f"{legs} legs, slope x mu x mass x P_x 50 x 50 x 10 x 10: {seconds:.3f} s")


if __name__ == "__main__":
    main()
