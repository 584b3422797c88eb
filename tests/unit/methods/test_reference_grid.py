"""The cached reference equals the reference, on and off the step grid."""

import numpy as np
import pytest

from mmbench.bench.scenario.model import load_scenario
from mmbench.methods.base import Observation
from mmbench.methods.common.reference_grid import ReferenceGrid


@pytest.mark.parametrize("name", ["circle", "waypoints", "line_min_jerk"])
def test_grid_matches_the_reference_on_and_off_the_grid(name):
    sc = load_scenario(name)
    grid = ReferenceGrid(sc.task())
    ref = sc.reference
    s0 = np.zeros(6)
    for k, t in [(0, 0.0), (7, 7 * sc.dt), (7, 0.0712), (sc.steps, sc.steps * sc.dt)]:
        obs = Observation(k, t, s0)
        p_ref, ff = grid.pair(obs)
        np.testing.assert_allclose(p_ref, ref.position(t), atol=1e-12)
        np.testing.assert_allclose(
            ff, (ref.position(t + sc.dt) - ref.position(t)) / sc.dt, atol=1e-9
        )
        np.testing.assert_allclose(grid.ahead(obs), ref.position(t + sc.dt), atol=1e-12)
