"""sizing: design-space exploration and sizing of electric series elastic actuators."""

__version__ = "0.1.0"
