"""Offline stages: footage -> sprites (extract) -> sprite bundle (build).

``precompute`` may import ``engine`` (for the file format); never the reverse.
"""
