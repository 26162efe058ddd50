"""Core library of clap: simulator, tasks, data, geometry, models, policies and evaluation."""

__version__ = "0.1.0"
