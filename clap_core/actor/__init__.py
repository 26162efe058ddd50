"""The fine-grained action predictor (CLAP's actor) and the RVT-2 baseline: encoders, multi-view
transformer, heads, training. See `model` for use."""
