"""Real missions: import sensor positions from CSV / GeoJSON, export solved routes for flight software."""
