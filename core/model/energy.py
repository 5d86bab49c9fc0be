"""The UAV energy model of the paper, eqs (1)-(7), as pure functions.

Units: metres, seconds, watts, joules, bits. Functions that take a length accept a float or a numpy array
of lengths and return the same shape.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike

from core.model.params import UavParams


def hover_power(uav: UavParams) -> float:
    """P_hover = sqrt((m g)^3 / (2 pi r_p^2 n_p rho)), eq (4), in W."""
    thrust = uav.mass_kg * uav.gravity
    return math.sqrt(
        thrust**3 / (2.0 * math.pi * uav.propeller_radius_m**2 * uav.num_propellers * uav.air_density)
    )


def move_power(uav: UavParams) -> float:
    """P_move = (P_max - P_idle) / v_max * v_UAV + P_idle, eq (5), in W."""
    return (uav.max_power_w - uav.idle_power_w) / uav.max_speed_mps * uav.speed_mps + uav.idle_power_w


def flight_power(uav: UavParams) -> float:
    """P_flight = P_hover + P_move: power drawn while flying, the bracket of eq (2), in W."""
    return hover_power(uav) + move_power(uav)


def flight_time(length_m: ArrayLike, uav: UavParams) -> np.ndarray | float:
    """T_flight = route length / v_UAV, eq (3), in s."""
    return (
        np.asarray(length_m, dtype=float) / uav.speed_mps
        if np.ndim(length_m)
        else float(length_m) / uav.speed_mps
    )


def flight_energy(length_m: ArrayLike, uav: UavParams) -> np.ndarray | float:
    """E_flight = T_flight (P_hover + P_move), eq (2), in J."""
    return flight_time(length_m, uav) * flight_power(uav)


def hover_time(data_volume_bits: ArrayLike, uav: UavParams) -> float:
    """T_hover = sum_i c_i^data / r_trans over the clusters, in s (eq 6)."""
    return float(np.sum(np.asarray(data_volume_bits, dtype=float))) / uav.transmission_rate_bps


def hover_energy(data_volume_bits: ArrayLike, uav: UavParams) -> float:
    """E_hover = sum_i c_i^data / r_trans * P_hover, eq (6), in J. ``data_volume_bits``: shape (K,)."""
    return hover_time(data_volume_bits, uav) * hover_power(uav)


def total_energy(length_m: ArrayLike, data_volume_bits: ArrayLike, uav: UavParams) -> np.ndarray | float:
    """E_total = E_flight + E_hover, eq (1), in J, for a route of ``length_m`` metres."""
    return flight_energy(length_m, uav) + hover_energy(data_volume_bits, uav)


def utility(length_m: ArrayLike, data_volume_bits: ArrayLike, uav: UavParams) -> np.ndarray | float:
    """UT_UAV = 1 / E_total, eq (7), in 1/J."""
    return 1.0 / total_energy(length_m, data_volume_bits, uav)


def energy_conserving_percent(baseline_j: float, method_j: float) -> float:
    """The paper's "Energy Conserving (%)": (E_baseline - E_method) / E_baseline * 100 (nan for a zero
    baseline)."""
    return (baseline_j - method_j) / baseline_j * 100.0 if baseline_j else math.nan
