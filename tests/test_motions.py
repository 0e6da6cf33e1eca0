"""Prescribed motions: distances, timing (table 4.38, 4.30), continuity, limits and errors."""

import math

import mujoco
import numpy as np
import pytest

from dem.errors import InputError
from dem.schema import load
from twin.motions import MotionPlan, Phase

XML = """
<mujoco>
  <compiler angle="degree"/>
  <worldbody>
    <body name="carriage">
      <joint name="plunge_joint" type="slide" axis="0 0 -1" range="0 0.02"/>
      <geom type="box" size="0.01 0.01 0.01"/>
      <body name="cutter_left"><joint name="cutter_left_joint" axis="1 0 0"/>
        <geom type="cylinder" size="0.0035 0.015"/></body>
      <body name="cutter_right"><joint name="cutter_right_joint" axis="1 0 0"/>
        <geom type="cylinder" size="0.0035 0.015"/></body>
      <body name="scoop"><joint name="wrist_joint" axis="0 1 0" range="-30 60"/>
        <geom type="box" size="0.01 0.004 0.003"/></body>
    </body>
  </worldbody>
  <actuator><position name="wrist" joint="wrist_joint" kp="10"/></actuator>
</mujoco>
"""


@pytest.fixture(scope="module")
def model():
    return mujoco.MjModel.from_xml_string(XML)


def plan(model, raw_phases):
    phases = load(list[Phase], raw_phases, "twin.motions")
    return MotionPlan(model, phases)


def test_plunge_covers_10_mm_at_2_mm_per_s(model):
    p = plan(model, [{"type": "translate", "name": "plunge", "joint": "plunge_joint",
                      "distance_m": 0.010, "speed_mps": 0.002, "ramp_s": 0.5}])
    # Table 4.30: 10 mm at 2 mm/s = 5 s of cruise, plus one ramp duration.
    assert p.window("plunge").end_s == pytest.approx(5.5, abs=1e-12)
    t = np.linspace(0.0, 6.0, 60001)
    q, qd, _ = p.evaluate(t)
    assert q[-1, 0] == pytest.approx(0.010, abs=1e-15)
    assert qd.max() == pytest.approx(0.002, rel=1e-12)
    # Trapezoidal rule on a piecewise-linear velocity with 1e-4 s samples: error ~ 1e-12 m.
    assert np.trapezoid(qd[:, 0], t) == pytest.approx(0.010, abs=1e-9)


def test_scoop_sample_chain_timing_matches_table_4_38(model):
    ramp = 0.4
    p = plan(model, [
        {"type": "rotate", "name": "scooping", "joint": "wrist", "angle_deg": 17,
         "rate_degps": 2.5, "ramp_s": ramp},
        {"type": "translate", "name": "ascend", "joint": "plunge_joint", "distance_m": 0.004,
         "speed_mps": 0.001, "ramp_s": ramp},
        {"type": "rotate", "name": "deposit", "joint": "wrist", "angle_deg": 40,
         "rate_degps": 5.0, "ramp_s": ramp},
    ])
    # 17 deg / 2.5 deg/s = 6.8 s; 40 deg / 5 deg/s = 8 s; each plus one ramp.
    assert p.window("scooping").end_s - p.window("scooping").start_s == pytest.approx(6.8 + ramp)
    assert p.window("deposit").end_s - p.window("deposit").start_s == pytest.approx(8.0 + ramp)
    assert p.window("ascend").start_s == pytest.approx(p.window("scooping").end_s)
    q, _, _ = p.evaluate(p.end_s + 1.0)
    wrist = p.joint_names.index("wrist_joint")
    assert q[wrist] == pytest.approx(math.radians(57.0), abs=1e-14)


def test_velocity_is_continuous_and_derivatives_consistent(model):
    p = plan(model, [{"type": "rotate", "name": "deposit", "joint": "wrist_joint",
                      "angle_deg": 40, "rate_degps": 5.0, "ramp_s": 0.5}])
    dt = 1e-4
    t = np.arange(-0.5, 9.5, dt)
    q, qd, qdd = p.evaluate(t)
    accel = math.radians(5.0) / 0.5
    # Continuous velocity: no jump larger than one step of the ramp acceleration.
    assert np.abs(np.diff(qd[:, 0])).max() <= accel * dt * (1 + 1e-9)
    # Central differences of q reproduce qd to O(dt^2 * jerk-free) = round-off level.
    fd = (q[2:, 0] - q[:-2, 0]) / (2 * dt)
    assert np.abs(fd - qd[1:-1, 0]).max() < accel * dt
    assert np.abs(qdd[:, 0]).max() == pytest.approx(accel)


def test_counter_rotating_spin_reaches_2000_rpm(model):
    p = plan(model, [{"type": "spin", "name": "spin", "joint": "cutter_left_joint",
                      "counter_joint": "cutter_right_joint", "speed_rpm": 2000,
                      "duration_s": 1.0, "ramp_s": 0.1}])
    omega = 2000 * 2 * math.pi / 60
    _, qd, _ = p.evaluate(0.5)
    left = p.joint_names.index("cutter_left_joint")
    right = p.joint_names.index("cutter_right_joint")
    assert qd[left] == pytest.approx(omega) and qd[right] == pytest.approx(-omega)
    q, qd, _ = p.evaluate(2.0)
    # Spin-up and spin-down ramps together lose one ramp of angle: omega * (T - ramp).
    assert q[left] == pytest.approx(omega * 0.9, rel=1e-12)
    assert qd[left] == 0.0


def test_short_move_becomes_a_triangle(model):
    p = plan(model, [{"type": "translate", "name": "nudge", "joint": "plunge_joint",
                      "distance_m": 0.0005, "speed_mps": 0.002, "ramp_s": 0.5}])
    t = np.linspace(0, 2, 20001)
    q, qd, _ = p.evaluate(t)
    assert q[-1, 0] == pytest.approx(0.0005, abs=1e-15)
    assert qd.max() < 0.002


def test_joint_limit_error_names_phase_and_joint(model):
    with pytest.raises(InputError) as err:
        plan(model, [{"type": "rotate", "name": "deposit", "joint": "wrist", "angle_deg": 70,
                      "rate_degps": 5}])
    assert err.value.path == "twin.motions.0"
    assert "deposit" in err.value.message and "wrist_joint" in err.value.message


def test_bad_phases_are_refused(model):
    with pytest.raises(InputError, match="cutter_left_joint"):
        plan(model, [{"type": "rotate", "name": "x", "joint": "nope", "angle_deg": 1,
                      "rate_degps": 1}])
    with pytest.raises(InputError, match="needs a slide joint"):
        plan(model, [{"type": "translate", "name": "x", "joint": "wrist_joint",
                      "distance_m": 0.001, "speed_mps": 0.001}])
    with pytest.raises(InputError, match="overlaps"):
        plan(model, [
            {"type": "rotate", "name": "a", "joint": "wrist", "angle_deg": 5, "rate_degps": 1},
            {"type": "rotate", "name": "b", "joint": "wrist", "angle_deg": 5, "rate_degps": 1,
             "start_s": "with_previous"},
        ])
    with pytest.raises(InputError) as err:
        plan(model, [{"type": "translate", "name": "x", "joint": "plunge_joint",
                      "distance_m": 0.001, "speed_mps": -1}])
    assert err.value.path == "twin.motions.0.speed_mps"
