"""Robot and scene description files (URDF), shipped as package data."""
