"""The energy model, eqs (1)-(7): hand-computed values and monotonic properties."""

import math

import numpy as np
import pytest

from core.model.energy import (
    energy_conserving_percent,
    flight_energy,
    flight_power,
    flight_time,
    hover_energy,
    hover_power,
    move_power,
    total_energy,
    utility,
)
from core.model.params import UavParams


def test_hover_power_matches_hand_computation():
    uav = UavParams(mass_kg=2.0, gravity=9.81, propeller_radius_m=0.2, num_propellers=4, air_density=1.225)
    # (m g)^3 = 19.62^3 = 7552.6; 2 pi r^2 n rho = 2 pi 0.04 * 4 * 1.225 = 1.23150
    assert hover_power(uav) == pytest.approx(math.sqrt(19.62**3 / (2 * math.pi * 0.04 * 4 * 1.225)))
    assert hover_power(uav) == pytest.approx(78.312, abs=1e-3)


def test_move_power_is_linear_in_speed():
    uav = UavParams(speed_mps=10, max_speed_mps=20, max_power_w=200, idle_power_w=20)
    assert move_power(uav) == pytest.approx((200 - 20) / 20 * 10 + 20)  # 110 W
    assert move_power(UavParams(speed_mps=20, max_speed_mps=20, max_power_w=200, idle_power_w=20)) == 200


def test_flight_and_hover_energy_hand_values():
    uav = UavParams()
    p = hover_power(uav) + move_power(uav)
    assert flight_power(uav) == pytest.approx(p)
    assert flight_time(10_000.0, uav) == pytest.approx(1000.0)  # 10 km at 10 m/s
    assert flight_energy(10_000.0, uav) == pytest.approx(1000.0 * p)
    volumes = np.full(20, 2.0e7)  # 20 clusters x 20 Mbit at 1 Mbit/s = 400 s of hovering
    assert hover_energy(volumes, uav) == pytest.approx(400.0 * hover_power(uav))
    e = total_energy(10_000.0, volumes, uav)
    assert e == pytest.approx(1000.0 * p + 400.0 * hover_power(uav))
    assert utility(10_000.0, volumes, uav) == pytest.approx(1.0 / e)


def test_vectorised_over_lengths():
    uav = UavParams()
    lengths = np.array([0.0, 1000.0, 2000.0])
    e = total_energy(lengths, np.full(3, 1e6), uav)
    assert e.shape == (3,)
    assert np.all(np.diff(e) > 0)


@pytest.mark.parametrize(
    "field,lo,hi",
    [
        ("mass_kg", 1.0, 3.0),
        ("air_density", 1.3, 1.0),
        ("propeller_radius_m", 0.25, 0.15),
        ("num_propellers", 8, 4),
    ],
)
def test_hover_power_monotonic(field, lo, hi):
    """Heavier -> more power; denser air, bigger or more propellers -> less power."""
    assert hover_power(UavParams(**{field: lo})) < hover_power(UavParams(**{field: hi}))


def test_energy_grows_with_distance_and_data():
    uav = UavParams()
    assert total_energy(5000.0, [1e6], uav) < total_energy(6000.0, [1e6], uav)
    assert total_energy(5000.0, [1e6], uav) < total_energy(5000.0, [2e6], uav)


def test_energy_conserving_percent():
    assert energy_conserving_percent(2.0e5, 1.5e5) == pytest.approx(25.0)


@pytest.mark.parametrize(
    "kwargs,word",
    [
        ({"mass_kg": -1.0}, "mass_kg"),
        ({"speed_mps": 0.0}, "speed_mps"),
        ({"num_propellers": 0}, "num_propellers"),
        ({"speed_mps": 30.0}, "max_speed_mps"),
        ({"air_density": float("nan")}, "air_density"),
        ({"idle_power_w": 300.0}, "max_power_w"),
    ],
)
def test_invalid_uav_params_name_the_field(kwargs, word):
    with pytest.raises(ValueError, match=word):
        UavParams(**kwargs)
