"""The compiled rainflow counter against the `rainflow` package, cycle by cycle."""

import numpy as np
import pytest
import rainflow

from dfid_fmi.metrics import pseudo_damage, rainflow_cycles


def _reference(x):
    return [(r, c, i1, i2) for r, _, c, i1, i2 in rainflow.extract_cycles(x)]


@pytest.mark.slow
@pytest.mark.parametrize("seed", range(6))
def test_every_cycle_matches_the_rainflow_package(seed):
    rng = np.random.default_rng(seed)
    for n in list(range(0, 12)) + [37, 200, 5000]:
        for x in (rng.normal(size=n), np.round(3 * rng.normal(size=n)),        # plateaus and repeated values
                  np.cumsum(rng.normal(size=n))):
            mine = list(zip(*rainflow_cycles(x))) if n >= 2 else []
            assert [(float(r), float(c), int(a), int(b)) for r, c, a, b in mine] == _reference(x), (seed, n)


def test_pseudo_damage_equals_the_package_sum():
    x = np.cumsum(np.random.default_rng(9).normal(size=100_000))
    ranges, counts = np.array(rainflow.count_cycles(x)).T
    assert pseudo_damage(x, 5.0) == pytest.approx(float(np.sum(counts * ranges ** 5.0)), rel=1e-12)
    assert pseudo_damage([1.0, 2.0], 5.0) == 0.0
