"""Bridges to other simulators (layer 4). Optional dependencies are imported lazily."""
