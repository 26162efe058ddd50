"""Core library of clap: simulator, tasks, data, geometry, models, policies and evaluation."""

from . import quiet

with quiet.silenced_output():  # pybullet prints its build time on import
    import pybullet  # noqa: F401

__version__ = "0.1.0"
