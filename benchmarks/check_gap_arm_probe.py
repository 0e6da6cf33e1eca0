"""Check the gap diagnosis' arm-signal probe against a MuJoCo-only run of the scoop chain.

The probe (twin.gap.probes.arm_signals) takes the tool-site acceleration straight from the
disturbance model (eq. 4.31); the twin drives the arm through it with servos. This runs
scoop_sample_chain_1g at 0.1 g in MuJoCo only (about a minute), differentiates the recorded
scoop_site position twice and prints, per phase and axis, the spectral line (Hann window,
64x zero padding, phase ends trimmed by 0.5 s) of both.

Usage: nice -n 10 python benchmarks/check_gap_arm_probe.py [--out runs/gap_arm_check]
"""

import argparse
import json
from pathlib import Path

import numpy as np

from dem.schema import load
from twin.gap import probes
from twin.scenario import load_raw
from twin.twin_config import TwinConfig
from twin.twin_run import TwinRun


def line(x: np.ndarray, dt: float) -> tuple[float, float]:
    """(frequency Hz, amplitude) of the largest line above 0.2 Hz."""
    x = x - x.mean()
    w = np.hanning(x.size)
    n = 64 * x.size
    s = np.abs(np.fft.rfft(x * w, n)) * (np.fft.rfftfreq(n, dt) > 0.2)
    k = int(np.argmax(s))
    return float(np.fft.rfftfreq(n, dt)[k]), float(2 * s[k] / w.sum())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--out", type=Path, default=Path("runs/gap_arm_check"))
    args = parser.parse_args()
    raw = load_raw("scoop_sample_chain_1g", ["twin.gravity_mps2=[0,0,-0.981]"])
    run = TwinRun(load(TwinConfig, raw["twin"], "twin"), None)
    phases = {w.name: (w.start_s, w.end_s) for w in run.plan.windows}
    run.run(args.out, None, None)
    series = np.load(args.out / "timeseries.npz")
    t, p = series["time_s"], series["sensor.scoop_site_pos"]
    dt = float(np.diff(t).mean())
    acc = np.gradient(np.gradient(p, dt, axis=0), dt, axis=0)
    model = probes.arm_signals(raw, phases, t, ["scoop_acc_x_mps2", "scoop_acc_z_mps2"])
    rows = {}
    for name, (start, end) in phases.items():
        inside = (t > start + 0.5) & (t < end - 0.5)
        for axis, channel in ((0, "scoop_acc_x_mps2"), (2, "scoop_acc_z_mps2")):
            rows[f"{name}.{channel}"] = {"mujoco": line(acc[inside, axis], dt),
                                         "probe": line(model[channel][inside], dt)}
            m, q = rows[f"{name}.{channel}"].values()
            print(f"{name:16s} {channel:18s} MuJoCo {m[0]:6.3f} Hz {m[1]:.3e} m/s^2   "
                  f"probe {q[0]:6.3f} Hz {q[1]:.3e} m/s^2")
    (args.out / "check.json").write_text(json.dumps({"phases": phases, "rows": rows}, indent=1))


if __name__ == "__main__":
    main()
