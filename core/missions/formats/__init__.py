"""The export formats, one module each: ``plan`` (QGroundControl .plan), ``geojson`` (GeoJSON),
``csv`` (waypoint CSV) and ``wpl`` (QGC WPL 110 .waypoints). ``core.missions.exporters`` picks one by name."""
