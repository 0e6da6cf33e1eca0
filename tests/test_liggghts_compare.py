"""Side by side with LIGGGHTS 3.8 (issue 3): the cheap check, the realised COR of the 150 mm drop.

Both engines integrate the same Hertz contact with LIGGGHTS's damping (our ``tsuji`` mode) at the
same dt from the same state, so they must realise the same COR (target: within 1 %). Skipped
where LIGGGHTS is not installed (it is not a dependency of the package).
"""

import importlib.util
import shutil
from pathlib import Path

import pytest

pytestmark = pytest.mark.skipif(shutil.which("liggghts") is None,
                                reason="liggghts is not on PATH (apt-get install liggghts)")


def _compare():
    file = Path(__file__).resolve().parent.parent / "liggghts" / "compare.py"
    spec = importlib.util.spec_from_file_location("liggghts_compare", file)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.parametrize("restitution", [0.1, 0.6424, 0.9])
def test_drop_cor_matches_liggghts_within_one_percent(restitution):
    # The input e is realised only approximately by the eq. 4.9 damping at dt = 5e-6 s (about
    # 7 steps per contact: 0.6424 -> 0.671), so the check is between engines, not against the
    # input. Target of issue 3: 1 %; the two agree to ~1e-14 (same update, same state).
    compare = _compare()
    theirs = compare.cor_liggghts(restitution)
    ours = compare.cor_ours(restitution)
    assert ours == pytest.approx(theirs, rel=0.01)
    assert theirs == pytest.approx(restitution, rel=0.25)  # a real bounce, not an artefact
