"""Force yield on numbers: how the offset follows the force."""

import pytest

from services.arm_jaco.force_yield import ForceYield, YieldSettings

DT = 0.01


def test_the_offset_grows_above_half_the_limit_holds_between_and_returns_below():
    y = ForceYield(YieldSettings(enabled=True), limit_n=5.0, dt=DT)
    assert y.update(2.0) == 0.0  # under the start (2.5 N): nothing to give
    y.update(3.5)  # 1 N over: 5 cm/s
    assert y.offset_m == pytest.approx(0.05 * 1.0 * DT)
    y.update(10.0)  # far over: capped at 10 cm/s
    assert y.offset_m == pytest.approx(0.05 * DT + 0.1 * DT)
    for _ in range(100):
        y.update(10.0)  # then at the 2 cm the comb may give
    assert y.offset_m == pytest.approx(0.02)
    assert y.update(2.0) == pytest.approx(0.02)  # between release (1.5 N) and start: hold
    assert y.update(1.0) == pytest.approx(0.02 - 0.005 * DT)  # under release: back at 5 mm/s
    for _ in range(1000):
        y.update(0.0)
    assert y.offset_m == 0.0


def test_disabled_never_yields():
    y = ForceYield(YieldSettings(enabled=False), limit_n=5.0, dt=DT)
    assert y.update(100.0) == 0.0 and y.offset_m == 0.0


@pytest.mark.parametrize("bad", [dict(start_fraction=0.2), dict(max_offset_m=0.0), dict(release_fraction=0.0)])
def test_inconsistent_settings_are_refused(bad):
    with pytest.raises(ValueError):
        YieldSettings(enabled=True, **bad)

