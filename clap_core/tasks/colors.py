"""The colour names and RGB values of RLBench, which GemBench's colour variations use."""

COLORS: dict[str, tuple[float, float, float]] = {
    "red": (1.0, 0.0, 0.0),
    "maroon": (0.5, 0.0, 0.0),
    "lime": (0.0, 1.0, 0.0),
    "green": (0.0, 0.5, 0.0),
    "blue": (0.0, 0.0, 1.0),
    "navy": (0.0, 0.0, 0.5),
    "yellow": (1.0, 1.0, 0.0),
    "cyan": (0.0, 1.0, 1.0),
    "magenta": (1.0, 0.0, 1.0),
    "silver": (0.75, 0.75, 0.75),
    "gray": (0.5, 0.5, 0.5),
    "orange": (1.0, 0.5, 0.0),
    "olive": (0.5, 0.5, 0.0),
    "purple": (0.5, 0.0, 0.5),
    "teal": (0.0, 0.5, 0.5),
    "azure": (0.0, 0.5, 1.0),
    "violet": (0.5, 0.0, 1.0),
    "rose": (1.0, 0.0, 0.5),
    "black": (0.0, 0.0, 0.0),
    "white": (1.0, 1.0, 1.0),
}

# Colours GemBench names beyond RLBench's list. Kept apart from COLORS so that `palette` never offers them
# as distractors and the scenes sampled from it stay as they were.
EXTRA_COLORS: dict[str, tuple[float, float, float]] = {
    "pink": (1.0, 0.6, 0.75),
}


def palette(exclude) -> list[str]:
    """Colour names for distractors, without `exclude` (the target colour and the colours a task
    keeps unseen until L2)."""
    return [c for c in COLORS if c not in set(exclude)]


def in_words(names) -> str:
    """Colour names as a list in words, for instructions: "red, blue and yellow"."""
    return ", ".join(names[:-1]) + f" and {names[-1]}"


def rgba(name: str, alpha: float = 1.0) -> tuple[float, float, float, float]:
    return (*(COLORS[name] if name in COLORS else EXTRA_COLORS[name]), alpha)
