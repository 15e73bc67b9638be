"""Kinematics of nominal and as-built robots: serial chains, loop closures, closed forms, the rod-
platform fast path.
"""
