"""The scene's node names, defined once. They are stable: a browser tab's own visibility of a shared node is
sent by name (``dashboard.tab_view.node_visibility``), and the browser tests read the nodes by name.

The shared scene (``dashboard.scene_view.SceneView``, every tab; a new tab receives all of them at once):

    /lights/sky
    /ground/grid, /ground/ticks/t<i>, /ground/axis_x, /ground/axis_y, /ground/scale_bar,
    /ground/scale_bar/label
    /wsn/sensors, /wsn/hulls, /wsn/labels/c<k>, /wsn/central, /wsn/sinks, /wsn/sink_offsets,
    /wsn/base, /wsn/base/label, /wsn/sites/<i>, /wsn/sites/<i>/label
    /uav/route, /uav/drops, /uav/model (flying), /uav/parked (waiting at the route's start)
    /baseline/route
    /air/wind_arrow, /air/wind_label (the wind, hidden in still air), /air/no_fly (the zones' prisms),
    /air/no_fly_outline (each zone's outline on the ground and the clearance kept around it)

One browser tab's own nodes (``dashboard.tab_view``, in ``client.scene``):

    /tab/replay/route, /tab/replay/sinks, /tab/pick/route, /tab/pick/sinks,
    /tab/front/route, /tab/front/sinks, /tab/current/route, /tab/chp_preference
    /tab/live/...: its own copy of the live layer, the shared names under ``OWN_LIVE_PREFIX``
"""

from __future__ import annotations

SKY_LIGHT = "/lights/sky"

GROUND_GRID = "/ground/grid"
AXIS_X = "/ground/axis_x"
AXIS_Y = "/ground/axis_y"
SCALE_BAR = "/ground/scale_bar"
SCALE_BAR_LABEL = "/ground/scale_bar/label"

SENSORS = "/wsn/sensors"
HULLS = "/wsn/hulls"
"""The clusters' outlines."""
CENTRAL = "/wsn/central"
"""The rings on the clusters' central nodes."""
SINKS = "/wsn/sinks"
SINK_OFFSETS = "/wsn/sink_offsets"
"""The ground lines from a central node to its cluster's sink, where they differ."""
BASE = "/wsn/base"
BASE_LABEL = "/wsn/base/label"

UAV_ROUTE = "/uav/route"
UAV_DROPS = "/uav/drops"
"""The vertical lines from the route down to the sinks."""
UAV_MODEL = "/uav/model"
"""The flying UAV model."""
UAV_PARKED = "/uav/parked"
"""The UAV model that waits at the route's start."""
BASELINE_ROUTE = "/baseline/route"
"""The central-sink route."""
WIND_ARROW = "/air/wind_arrow"
"""A flat arrow near the ground's north-east corner at flight height, pointing where the air goes."""
WIND_LABEL = "/air/wind_label"
"""'wind 8 m/s from 270°' over the arrow."""
NO_FLY = "/air/no_fly"
"""The no-fly zones: translucent prisms from the ground up to the flight height."""
NO_FLY_OUTLINE = "/air/no_fly_outline"
"""Each zone's outline on the ground, and the clearance the route keeps around it (thinner)."""

REPLAY_ROUTE = "/tab/replay/route"
REPLAY_SINKS = "/tab/replay/sinks"
PICK_ROUTE = "/tab/pick/route"
PICK_SINKS = "/tab/pick/sinks"
FRONT_ROUTE = "/tab/front/route"
FRONT_SINKS = "/tab/front/sinks"
"""The route of the point a tab shows from the front (Front tab's "Show point")."""
CURRENT_ROUTE = "/tab/current/route"
"""A tab's thin line of the partners' current route."""
CHP_PREFERENCE = "/tab/chp_preference"
"""A tab's sink candidates coloured by the CHP's Q-values (``dashboard.tab_view.preference_view``)."""
OWN_LIVE_PREFIX = "/tab/live"
"""A tab's own copy of the live layer (``SceneView(live_only=True)``): the shared names under this one."""


def ground_tick(i: int) -> str:
    """The ``i``-th tick label along the ground's edges."""
    return f"/ground/ticks/t{i}"


def cluster_label(k: int) -> str:
    """The label of the cluster with index ``k``."""
    return f"/wsn/labels/c{k}"


def site(i: int) -> str:
    """Launch site ``i``'s box (sites 1, 2 ...: site 0 is the base)."""
    return f"/wsn/sites/{i}"


def site_label(i: int) -> str:
    return f"{site(i)}/label"
