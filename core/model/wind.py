"""Wind: the UAV's power at its airspeed, and leg costs that depend on the direction flown (Model note 33).

The paper's power model (eqs 2-5) is for still air: a leg of length L flown at the ground speed v takes
L / v seconds at P_hover + P_move(v). In a wind w (the air's velocity over the ground) the UAV flies the same
ground track at the same ground speed, so the leg still takes L / v seconds, but the propellers work at the
*airspeed* a = |v u - w| (u the unit heading of the leg): its power is P_hover + P_move(a). Hovering over a
sink holds the UAV still over the ground, which needs airspeed a = |w|: P_hover + (P_move(|w|) - P_idle),
so that no wind gives the paper's hover power exactly. Climbs and descents are priced as in still air.

The planners keep working on lengths: a leg's *planning length* is the length that would cost the same
energy in still air, L x (P_hover + P_move(a)) / (P_hover + P_move(v)). Energies computed from planning
lengths at the still-air power per metre are then exact, and a tour and its reverse differ. ``in_wind``
gives the scenario the planners see: its ``distance_matrix`` and site distances hold planning lengths, its
``ground`` the scenario with ground lengths (what is flown, shown and exported). Without wind (None or
speed 0) ``in_wind`` returns the scenario itself: every result is the still-air one to the joule.

Directions follow weather reports: ``from_deg`` is where the wind blows *from*, clockwise from north; the
scenario frame has x east and y north (``core.missions.geo``).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from core.model.energy import flight_energy, flight_power, hover_power, hover_time, total_energy
from core.model.params import UavParams


class WindError(ValueError):
    """A wind that cannot be flown in or parsed; the message names the problem in one line."""


@dataclass(frozen=True)
class Wind:
    """A steady, uniform wind.

    Attributes:
        speed_mps: wind speed (m/s, >= 0).
        from_deg: the direction it blows from, degrees clockwise from north (0 north, 90 east, 270 west).
        any_direction: plan for a wind of up to ``speed_mps`` from any direction: every leg is priced at its
            worst heading (a head wind), so the plan holds whatever the direction turns out to be.
    """

    speed_mps: float
    from_deg: float = 0.0
    any_direction: bool = False

    def __post_init__(self) -> None:
        s, d = self.speed_mps, self.from_deg
        if isinstance(s, bool) or not isinstance(s, (int, float)) or not math.isfinite(s) or s < 0:
            raise WindError(f"wind speed must be a finite number >= 0 m/s, got {s!r}")
        if isinstance(d, bool) or not isinstance(d, (int, float)) or not math.isfinite(d):
            raise WindError(f"wind direction must be a finite number of degrees, got {d!r}")
        object.__setattr__(self, "speed_mps", float(s))
        object.__setattr__(self, "from_deg", float(d) % 360.0)

    @property
    def calm(self) -> bool:
        """No wind: plans are the still-air ones."""
        return self.speed_mps == 0.0

    @property
    def velocity(self) -> np.ndarray:
        """(2,) the air's velocity over the ground (east, north) in m/s: it moves *towards* from + 180°."""
        t = math.radians(self.from_deg)
        return np.array([-self.speed_mps * math.sin(t), -self.speed_mps * math.cos(t)])

    def describe(self) -> str:
        """'8 m/s from 270°' (or 'up to 8 m/s from any direction')."""
        if self.any_direction:
            return f"up to {self.speed_mps:g} m/s from any direction"
        return f"{self.speed_mps:g} m/s from {self.from_deg:g}°"

    def to_dict(self) -> dict[str, Any]:
        doc: dict[str, Any] = {"speed_mps": self.speed_mps, "from_deg": self.from_deg}
        if self.any_direction:
            doc["any_direction"] = True
        return doc

    @classmethod
    def from_dict(cls, doc: Any, source: str = "wind") -> Wind:
        if not isinstance(doc, dict) or "speed_mps" not in doc:
            raise WindError(f'{source}: must be {{"speed_mps": ..., "from_deg": ...}}, got {doc!r}')
        try:
            return cls(doc["speed_mps"], doc.get("from_deg", 0.0), bool(doc.get("any_direction", False)))
        except WindError as e:
            raise WindError(f"{source}: {e}") from None

    @classmethod
    def parse(cls, text: str) -> Wind:
        """'SPEED,FROM_DEG' as typed on the command line, e.g. '8,270'."""
        parts = [p.strip() for p in str(text).split(",")]
        if len(parts) != 2 or not all(parts):
            raise WindError(
                f"wind must be SPEED,FROM_DEG (m/s, degrees from north), e.g. 8,270; got {text!r}"
            )
        try:
            speed, direction = float(parts[0]), float(parts[1])
        except ValueError:
            raise WindError(f"wind must be two numbers SPEED,FROM_DEG, e.g. 8,270; got {text!r}") from None
        return cls(speed, direction)

    @classmethod
    def parse_any(cls, text: str) -> Wind:
        """'SPEED' of ``--wind-any``: a wind of up to SPEED m/s from any direction."""
        try:
            speed = float(str(text).strip())
        except ValueError:
            raise WindError(f"wind speed must be a number of m/s, got {text!r}") from None
        return cls(speed, 0.0, any_direction=True)


def _slope(uav: UavParams) -> float:
    """dP_move / d(airspeed), eq (5) (W per m/s)."""
    return (uav.max_power_w - uav.idle_power_w) / uav.max_speed_mps


def power_at_airspeed(airspeed_mps: np.ndarray | float, uav: UavParams) -> np.ndarray | float:
    """P_hover + P_move(a): the power of flight at airspeed ``a`` (eqs 4-5), in W."""
    return hover_power(uav) + _slope(uav) * np.asarray(airspeed_mps, dtype=float) + uav.idle_power_w


def hover_power_in_wind(uav: UavParams, wind: Wind | None) -> float:
    """The power of holding still over a sink (W): P_hover in still air, P_hover + P_move(|w|) - P_idle in a
    wind (the rotor flies at airspeed |w| to stay put)."""
    if wind is None or wind.calm:
        return hover_power(uav)
    return hover_power(uav) + _slope(uav) * wind.speed_mps


def airspeeds(dx: np.ndarray, dy: np.ndarray, uav: UavParams, wind: Wind) -> np.ndarray:
    """The airspeed (m/s) of legs with ground displacement (dx, dy) flown at ``uav.speed_mps`` over the
    ground: |v u - w|; v + |w| (a head wind) for ``any_direction``; v for a leg of zero length."""
    dx, dy = np.broadcast_arrays(np.asarray(dx, dtype=float), np.asarray(dy, dtype=float))
    v = uav.speed_mps
    if wind.any_direction:
        return np.full(dx.shape, v + wind.speed_mps)
    length = np.hypot(dx, dy)
    safe = np.where(length > 0, length, 1.0)
    wx, wy = wind.velocity
    ax = np.where(length > 0, v * dx / safe, 0.0) - np.where(length > 0, wx, 0.0)
    ay = np.where(length > 0, v * dy / safe, v) - np.where(length > 0, wy, 0.0)
    return np.hypot(ax, ay)


def energy_factor(dx: np.ndarray, dy: np.ndarray, uav: UavParams, wind: Wind) -> np.ndarray:
    """Planning length over ground length of legs (dx, dy): their power at airspeed over the still-air
    flight power (1 without wind)."""
    return power_at_airspeed(airspeeds(dx, dy, uav, wind), uav) / flight_power(uav)


def leg_energy(start: np.ndarray, end: np.ndarray, uav: UavParams, wind: Wind | None) -> float:
    """The energy (J) of flying straight from ``start`` to ``end`` (x, y in metres) at flight height."""
    d = np.asarray(end, dtype=float) - np.asarray(start, dtype=float)
    length = float(np.hypot(d[0], d[1]))
    if wind is None or wind.calm:
        return length / uav.speed_mps * flight_power(uav)
    a = float(airspeeds(d[0], d[1], uav, wind))
    return length / uav.speed_mps * float(power_at_airspeed(a, uav))


@dataclass(frozen=True, eq=False)
class AirLegs:
    """A scenario's legs in a wind, for one UAV: the planning lengths the planners see (module docstring).

    Attributes:
        uav: the UAV they were priced for (its speed and power model).
        wind: the wind.
        matrix: (N+1, N+1) planning lengths between nodes (index N the base), from row to column.
        out: (S, N) planning lengths from each site to each sensor.
        back: (S, N) planning lengths from each sensor back to each site.
        max_airspeed_mps: the largest airspeed any leg needs.
    """

    uav: UavParams
    wind: Wind
    matrix: np.ndarray
    out: np.ndarray
    back: np.ndarray
    max_airspeed_mps: float


def air_legs(scenario, uav: UavParams, wind: Wind) -> AirLegs:
    """The planning lengths of every leg of ``scenario`` (a scenario with ground lengths) in ``wind``.

    Raises ``WindError`` (one line) when a leg needs an airspeed over the UAV's maximum: the UAV cannot hold
    its ground speed flying it."""
    if scenario.distance == "explicit":
        raise WindError("wind needs coordinates: an explicit-distance instance has no headings")
    pts = scenario.positions
    if scenario.base_station is not None:
        pts = np.vstack([pts, scenario.base_station])
    diff = pts[None, :, :] - pts[:, None, :]  # from row to column
    speed = airspeeds(diff[..., 0], diff[..., 1], uav, wind)
    ground = scenario.distance_matrix
    matrix = np.zeros_like(ground)
    m = len(pts)
    matrix[:m, :m] = ground[:m, :m] * (power_at_airspeed(speed, uav) / flight_power(uav))
    worst = float(speed.max()) if speed.size else uav.speed_mps
    sites = scenario.sites
    site_d = scenario.site_distances
    if len(sites):
        to = scenario.positions[None, :, :] - sites[:, None, :]  # site -> sensor
        s_out = airspeeds(to[..., 0], to[..., 1], uav, wind)
        s_back = airspeeds(-to[..., 0], -to[..., 1], uav, wind)
        out = site_d * (power_at_airspeed(s_out, uav) / flight_power(uav))
        back = site_d * (power_at_airspeed(s_back, uav) / flight_power(uav))
        worst = max(worst, float(s_out.max()), float(s_back.max()))
    else:
        out = back = site_d
    if worst > uav.max_speed_mps + 1e-9:
        into = "into the wind" if wind.any_direction else f"towards {wind.from_deg:g}° (into the wind)"
        raise WindError(
            f"wind {wind.describe()}: a leg flown {into} needs airspeed {worst:.1f} m/s to hold "
            f"the {uav.speed_mps:g} m/s ground speed, over the UAV's maximum {uav.max_speed_mps:g} m/s "
            "(a slower ground speed or a faster UAV would fly it)"
        )
    if getattr(scenario, "no_fly", None) is not None:  # legs bent around no-fly zones: priced leg by leg
        price_detours(scenario, pts, pts, ground[:m, :m], matrix[:m, :m], uav, wind)
        if len(sites):
            price_detours(scenario, sites, scenario.positions, site_d, out, uav, wind)
            price_detours(scenario, scenario.positions, sites, site_d.T, back.T, uav, wind)
    return AirLegs(uav, wind, matrix, out, back, worst)


def price_detours(scenario, a, b, ground, planned, uav: UavParams, wind: Wind) -> None:
    """Re-price in ``planned`` (in place) the legs a[i] -> b[j] whose ground length is a detour around the
    scenario's no-fly zones: each straight piece of the detour at its own heading (the path is the shortest
    over the ground, ``NoFlyZones.path``, the one the exports fly)."""
    straight = np.sqrt(((a[:, None, :] - b[None, :, :]) ** 2).sum(axis=-1))
    if scenario.distance == "euc_2d":
        straight = np.floor(straight + 0.5)
    for i, j in zip(*np.nonzero(ground > straight + 1e-9)):
        path = scenario.no_fly.path(a[i], b[j])
        d = np.diff(path, axis=0)
        pieces = np.hypot(d[:, 0], d[:, 1])
        planned[i, j] = float((pieces * energy_factor(d[:, 0], d[:, 1], uav, wind)).sum())


def in_wind(scenario, uav: UavParams):
    """The scenario the planners see for ``uav`` in the scenario's wind (module docstring): itself when it
    has no wind or a calm one, else a copy whose distances are planning lengths (``Scenario.air``)."""
    wind = scenario.wind
    if wind is None or wind.calm:
        return scenario
    if scenario.air is not None:
        if scenario.air.uav == uav:
            return scenario
        scenario = scenario.ground
    cache = scenario.__dict__.setdefault("_in_wind", {})  # one set of planning lengths per UAV
    if uav not in cache:
        cache.clear()
        cache[uav] = dataclasses.replace(scenario, air=air_legs(scenario, uav, wind))
    return cache[uav]


def one_flight_energy(scenario, uav: UavParams, tour_length: np.ndarray | float) -> np.ndarray | float:
    """E_total (J), eq (1), of routes of horizontal (planning) length ``tour_length`` flown as one flight in
    ``scenario`` (climb and descent 2h added at a base), hovering in the scenario's wind."""
    climb = 2.0 * scenario.flight_height_m if scenario.has_base else 0.0
    length = np.asarray(tour_length, dtype=float) + climb
    volumes = scenario.cluster_data_volume(uav.data_volume_bits)
    if scenario.wind is None or scenario.wind.calm:
        return total_energy(length, volumes, uav)
    return flight_energy(length, uav) + hover_time(volumes, uav) * hover_power_in_wind(uav, scenario.wind)
