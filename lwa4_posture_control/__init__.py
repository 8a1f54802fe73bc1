"""Null-space posture control of a 7-DoF SCHUNK LWA4D arm toward lower force on a person."""

__version__ = '0.1.0'
