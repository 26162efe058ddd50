"""What the words of an instruction mean, for matching what a person types to a variation: each word becomes
concepts (press and push are one, lowest is bottom, grey is the palette's gray), with a kind that says how much
it tells variations apart. Instructions and typed text go through the same reading, so a synonym listed here
works both ways."""

from __future__ import annotations

import re
from dataclasses import dataclass

from .colors import COLORS, EXTRA_COLORS

PALETTE = tuple(COLORS) + tuple(EXTRA_COLORS)

# How much a concept of each kind tells variations apart: a colour or a drawer's position decides the
# variation, an object the task, a verb often only the family (open or close).
WEIGHTS = {"colour": 3.0, "position": 3.0, "number": 2.0, "object": 2.0, "action": 1.0, "word": 1.0}

# Words that carry nothing about which scene is meant (articles, pronouns, politeness, prepositions). The
# particles up, down, out and off stay: a drawer pulled out is opened, a lid folded down is closed.
STOPWORDS = frozenset("""
a an the this that these those it its them they their one ones other another each every some any
of on onto in into inside to toward towards at by for from with within over under upon
and or then after before finally first next last also while when whose which where so
is are be been being was were will would should could may might must shall do does did done
please pls kindly just now go try i you we me my your our robot arm gripper hand
sure let lets want need like there here again all way order sequence sequentially
""".split())

# Concept groups: the concept's name, its kind, and the words that mean it. Inflections (pushed, cubes)
# are reduced to these forms before lookup.
_GROUPS: list[tuple[str, str, str]] = [
    # actions
    ("push", "action", "push press hit depress tap click punch poke bump"),
    ("slide", "action", "slide shove nudge scoot glide"),
    ("drag", "action", "drag haul tow"),
    ("pull", "action", "pull yank tug draw"),
    ("open", "action", "open unclose unlatch"),
    ("close", "action", "close shut seal"),
    ("grasp", "action", "grasp grab grip take pick seize hold get fetch clutch snatch"),
    ("lift", "action", "lift raise hoist elevate flip"),
    ("put", "action", "put place set leave stash stow store move drop deposit insert bring carry transfer "
                      "clear"),
    ("stack", "action", "stack pile heap nest"),
    ("screw", "action", "screw twist fit install"),
    ("turn", "action", "turn switch activate illuminate"),
    ("swing", "action", "swing fold"),
    ("build", "action", "build make construct assemble form create"),
    ("use", "action", "use"),
    # drawer and shelf positions
    ("bottom", "position", "bottom lowest lower bottommost lowermost low"),
    ("top", "position", "top upper uppermost highest topmost high"),
    ("middle", "position", "middle mid center centre central midmost"),
    ("middle-bottom", "position", "midbottom"),  # of four drawers; phrases below make these words
    ("middle-top", "position", "midtop"),
    # objects
    ("block", "object", "block cube brick"),
    ("cup", "object", "cup mug glass beaker tumbler"),
    ("target", "object", "target goal square marker spot patch pad zone area mark tile sphere ball orb "
                         "destination"),
    ("button", "object", "button"),
    ("drawer", "object", "drawer"),
    ("cabinet", "object", "cabinet cupboard chest dresser closet pantry wardrobe"),
    ("fridge", "object", "fridge refrigerator freezer icebox"),
    ("microwave", "object", "microwave"),
    ("laptop", "object", "laptop computer notebook"),
    ("screen", "object", "screen display monitor"),
    ("lid", "object", "lid cover cap hood"),
    ("door", "object", "door"),
    ("handle", "object", "handle knob"),
    ("box", "object", "box crate carton"),
    ("jar", "object", "jar pot container"),
    ("toilet", "object", "toilet loo wc commode lavatory"),
    ("seat", "object", "seat"),
    ("grill", "object", "grill barbecue bbq griddle"),
    ("lamp", "object", "lamp light"),
    ("bulb", "object", "bulb lightbulb"),
    ("holder", "object", "holder stand casing socket"),
    ("money", "object", "money cash bill banknote note dollar"),
    ("safe", "object", "safe vault strongbox lockbox"),
    ("shelf", "object", "shelf rack compartment"),
    ("shoe", "object", "shoe sneaker boot"),
    ("grocery", "object", "grocery food shopping provision"),
    ("crackers", "object", "crackers cracker biscuit"),
    ("soup", "object", "soup tin"),
    ("can", "object", "can"),
    ("mustard", "object", "mustard"),
    ("sugar", "object", "sugar"),
    ("bottle", "object", "bottle"),
    ("cylinder", "object", "cylinder tube"),
    ("star", "object", "star"),
    ("moon", "object", "moon crescent"),
    ("duck", "object", "duck duckie ducky toy"),
    ("stick", "object", "stick rod pole baton"),
    ("tower", "object", "tower"),
    ("tall", "word", "tall taller"),
]

# Several words read as one (on the base forms, before anything else): "light bulb" is a bulb, not a lamp;
# "on top of" says where, not which drawer; "pick up" is one grasp; "lower middle" and "second from the
# bottom" are the middle-bottom drawer of four.
_PHRASES: list[tuple[str, str]] = [
    (r"light bulb", "bulb"), (r"on top of", "onto"), (r"on to", "onto"), (r"pick up", "pick"),
    (r"rubber duck", "duck"), (r"can of soup", "soup can"), (r"box of crackers", "crackers box"),
    (r"box of sugar", "sugar box"), (r"bottle of mustard", "mustard bottle"),
    (r"a couple of", "2"), (r"a pair of", "2"),
    (r"middle (bottom|lower|lowest|low)|(bottom|lower|low) middle|(second|2nd) (lowest|bottom|lower)", "midbottom"),
    (r"middle (top|upper|high)|(top|upper|high) middle|(second|2nd) (highest|top|upper)", "midtop"),
    (r"(second|2nd) (\w+ )?from (the )?bottom", r"midbottom \2"),
    (r"(second|2nd) (\w+ )?from (the )?top", r"midtop \2"),
    # "close the open box": after an article, open and closed say how the object is, not what to do with it
    (r"(the|a|an|this|that) (open|close|shut) (?=[a-z])", r"\1 "),
]
_PHRASE_PATTERNS = [(re.compile(rf"\b(?:{pattern})\b"), replacement) for pattern, replacement in _PHRASES]

# Concepts a word of another one may mean, and how surely: the middle drawer of three is the nearest to
# either middle drawer of four.
NEAR: dict[str, dict[str, float]] = {"middle-bottom": {"middle": 0.6}, "middle-top": {"middle": 0.6}}

NUMBERS = {"two": 2, "three": 3, "four": 4, "five": 5, "six": 6, "both": 2, "pair": 2, "couple": 2}

# Colour words beyond the palette's names, with the palette entries they can mean and how surely (1: the
# same entry, 0.8: a name people use for both, less: a neighbouring colour). "grey" is gray; violet and
# purple are two entries of the palette, so each is only a near name of the other.
COLOUR_WORDS: dict[str, dict[str, float]] = {
    "grey": {"gray": 1.0, "silver": 0.5},
    "gray": {"gray": 1.0, "silver": 0.5},
    "silver": {"silver": 1.0, "gray": 0.5},
    "purple": {"purple": 1.0, "violet": 0.8},
    "violet": {"violet": 1.0, "purple": 0.8},
    "lilac": {"violet": 0.8, "purple": 0.6}, "lavender": {"violet": 0.8, "purple": 0.6},
    "pink": {"pink": 1.0, "rose": 0.8, "magenta": 0.6},
    "rose": {"rose": 1.0, "pink": 0.8, "magenta": 0.5},
    "magenta": {"magenta": 1.0, "rose": 0.5, "pink": 0.5},
    "fuchsia": {"magenta": 1.0, "rose": 0.6}, "hot pink": {"magenta": 0.8, "rose": 0.8},
    "red": {"red": 1.0, "maroon": 0.6, "rose": 0.4},
    "maroon": {"maroon": 1.0, "red": 0.5}, "dark red": {"maroon": 1.0}, "burgundy": {"maroon": 1.0},
    "wine": {"maroon": 0.8}, "crimson": {"maroon": 0.7, "red": 0.7}, "brown": {"maroon": 0.6, "olive": 0.4},
    "blue": {"blue": 1.0, "navy": 0.6, "azure": 0.6},
    "navy": {"navy": 1.0, "blue": 0.5}, "dark blue": {"navy": 1.0}, "navy blue": {"navy": 1.0},
    "azure": {"azure": 1.0, "blue": 0.5, "cyan": 0.4}, "light blue": {"azure": 1.0, "cyan": 0.6},
    "sky blue": {"azure": 1.0}, "bright blue": {"azure": 0.8, "blue": 0.6},
    "cyan": {"cyan": 1.0, "azure": 0.4, "teal": 0.4}, "aqua": {"cyan": 1.0}, "turquoise": {"cyan": 0.8, "teal": 0.8},
    "teal": {"teal": 1.0, "cyan": 0.4}, "blue green": {"teal": 1.0}, "dark cyan": {"teal": 1.0},
    "green": {"green": 1.0, "lime": 0.6}, "dark green": {"green": 1.0},
    "lime": {"lime": 1.0, "green": 0.5}, "light green": {"lime": 1.0}, "bright green": {"lime": 1.0},
    "lime green": {"lime": 1.0},
    "olive": {"olive": 1.0, "green": 0.4}, "olive green": {"olive": 1.0}, "khaki": {"olive": 0.8},
    "dark yellow": {"olive": 1.0},
    "yellow": {"yellow": 1.0, "olive": 0.4}, "gold": {"yellow": 0.8, "olive": 0.5}, "golden": {"yellow": 0.8},
    "orange": {"orange": 1.0},
    "black": {"black": 1.0}, "dark grey": {"gray": 0.7, "black": 0.5}, "dark gray": {"gray": 0.7, "black": 0.5},
    "white": {"white": 1.0}, "ivory": {"white": 0.8}, "cream": {"white": 0.8},
    "light grey": {"silver": 1.0, "gray": 0.5}, "light gray": {"silver": 1.0, "gray": 0.5},
}
COLOUR_WORDS.update({name: {name: 1.0} for name in PALETTE if name not in COLOUR_WORDS})

_CONCEPT_OF: dict[str, str] = {}
KIND: dict[str, str] = {}
for _concept, _kind, _words in _GROUPS:
    KIND[_concept] = _kind
    for _w in _words.split():
        _CONCEPT_OF[_w] = _concept
for _name in PALETTE:
    KIND[f"colour:{_name}"] = "colour"

_IRREGULAR = {"shelves": "shelf", "took": "take", "taken": "take", "held": "hold", "got": "get", "lit": "light",
              "built": "build", "made": "make", "brought": "bring"}


@dataclass(frozen=True)
class Word:
    """One typed word (or phrase) and what it means: concepts with how surely each is meant."""

    typed: str
    meanings: tuple[tuple[str, float], ...]

    @property
    def weight(self) -> float:
        return max(WEIGHTS[kind_of(c)] for c, _ in self.meanings)

    def credit(self, concepts) -> float:
        """How much of this word a set of concepts explains (0 to 1)."""
        return max((sure for c, sure in self.meanings if c in concepts), default=0.0)


def kind_of(concept: str) -> str:
    if concept.startswith("#"):
        return "number"
    return KIND.get(concept, "word")


def _inflections(word: str) -> list[str]:
    """Base forms a word may be an inflection of, likeliest first (cubes: cube, cub)."""
    forms = [word]
    if word in _IRREGULAR:
        forms.append(_IRREGULAR[word])
    if word.endswith("ies") and len(word) > 4:
        forms.append(word[:-3] + "y")
    if word.endswith("es") and len(word) > 3:
        forms.append(word[:-2])
    if word.endswith("s") and not word.endswith("ss") and len(word) > 3:
        forms.append(word[:-1])
    for suffix in ("ing", "ed"):
        if word.endswith(suffix) and len(word) > len(suffix) + 2:
            stem = word[:-len(suffix)]
            forms += [stem, stem + "e"]
            if len(stem) > 2 and stem[-1] == stem[-2]:  # grabbed, dropping
                forms.append(stem[:-1])
    return forms


def _base(word: str) -> str:
    """The form of `word` the vocabulary knows (pushed: push), or the word itself."""
    for form in _inflections(word):
        if form in _CONCEPT_OF or form in COLOUR_WORDS or form in NUMBERS or form in STOPWORDS:
            return form
    return word


def tokens(text: str) -> list[str]:
    """Lower-case words and numbers; hyphens and punctuation split ("middle-bottom": middle, bottom)."""
    text = text.lower().replace("'s", "")
    return re.findall(r"[a-z]+|\d+", text)


def _apply_phrases(words: list[str]) -> list[str]:
    joined = " ".join(words)
    for pattern, replacement in _PHRASE_PATTERNS:
        joined = pattern.sub(replacement, joined)
    return joined.split()


def said_words(text: str) -> set[str]:
    """The words `text` says, its phrases read ("the open box" says box, not open)."""
    return set(_apply_phrases(tokens(text)))


def read(text: str, known: frozenset[str] = frozenset()) -> tuple[list[Word], list[str]]:
    """The meaningful words of `text` and the words it has that mean nothing to the vocabulary.

    `known` adds words (of the tasks' instructions) that stand for themselves (crackers, jello, handle)."""
    words = [_base(w) for w in tokens(text)]
    words = _apply_phrases(words)
    out: list[Word] = []
    unknown: list[str] = []
    i = 0
    while i < len(words):
        w = words[i]
        two = f"{w} {words[i + 1]}" if i + 1 < len(words) else ""
        if two in COLOUR_WORDS:
            out.append(_colour(two))
            i += 2
            continue
        i += 1
        if w == "can" and (i == 1 or (i < len(words) and words[i] in {"you", "i", "we"})):
            continue  # "can you ...": a question, not a soup can
        if w in COLOUR_WORDS:
            out.append(_colour(w))
        elif w.isdigit() or w in NUMBERS:
            out.append(Word(w, ((f"#{int(w) if w.isdigit() else NUMBERS[w]}", 1.0),)))
        elif w in STOPWORDS:
            continue
        elif w in _CONCEPT_OF:
            concept = _CONCEPT_OF[w]
            out.append(Word(w, ((concept, 1.0), *NEAR.get(concept, {}).items())))
        elif w in known:
            out.append(Word(w, ((w, 1.0),)))
        else:
            unknown.append(w)
    return out, unknown


def _colour(word: str) -> Word:
    return Word(word, tuple((f"colour:{name}", sure) for name, sure in COLOUR_WORDS[word].items()))


def vocabulary_words() -> frozenset[str]:
    """Every word the vocabulary itself reads as a concept (for spelling correction)."""
    return frozenset(_CONCEPT_OF) | frozenset(w for w in COLOUR_WORDS if " " not in w) | frozenset(NUMBERS)
