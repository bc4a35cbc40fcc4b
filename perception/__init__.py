"""Perception: depth frames to hand states (see DESIGN.md)."""
