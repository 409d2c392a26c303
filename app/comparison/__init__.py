"""The mechanisms compared: forces, table, lesson (no viser, no fastapi)."""
