"""User-facing errors survive a trip through pickle (Dask workers and process pools send them)."""

import pickle

from dem.errors import BlowUpError, InputError


def test_errors_round_trip_through_pickle_with_their_fields():
    blowup = pickle.loads(pickle.dumps(BlowUpError(12, 3.5e-4, 7, "overlap 0.3 of the radius")))
    assert (blowup.step, blowup.time_s, blowup.particle) == (12, 3.5e-4, 7)
    assert "step 12" in str(blowup) and "particle 7" in str(blowup)
    bad = pickle.loads(pickle.dumps(InputError("dem.dt_s", "too large")))
    assert (bad.path, bad.message, str(bad)) == ("dem.dt_s", "too large", "dem.dt_s: too large")
