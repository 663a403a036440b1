"""Shipped configuration files (robots, terrains, primitives, benchmark suites)."""
