"""The fine-grained action predictor (CLAP's actor) and the RVT-2 baseline: encoders, multi-view
transformer, heads, training. See `model` for use and `training` for `clap train-actor`."""

from .config import ActorConfig
from .model import Actor, ActorPrediction, RVT2

__all__ = ["ActorConfig", "Actor", "ActorPrediction", "RVT2"]
