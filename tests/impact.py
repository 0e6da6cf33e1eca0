"""Test helper shared by the impact tests: step a simulation through its one impact."""

MAX_STEPS = 1_000_000


def step_through_impact(sim) -> None:
    """Step `sim` one step at a time until a contact has begun and ended (asserted)."""
    touched = touching = False
    for _ in range(MAX_STEPS):
        sim.step(1)
        touching = sim.state.contact_count.sum() > 0
        touched |= touching
        if touched and not touching:
            break
    assert touched and not touching  # the impact is over
