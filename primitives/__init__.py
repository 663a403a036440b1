"""Offline optimization of motion primitives. Not built yet: see the primitives issue."""
