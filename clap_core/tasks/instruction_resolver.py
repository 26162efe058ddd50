"""Which variation a person's own words mean. Every variation's instructions (the task files' templates) and
the typed text are read into concepts (`instruction_words`: synonyms, the palette's colours, positions,
numbers), and each variation is scored by how much of the text its best-fitting instruction explains (recall,
helped by the words of its other instructions: a person mixes wordings) and how much of that instruction the
text says (precision: "press the navy button" is push_button+3, not the navy-then-teal sequence).

One clear best fit is picked. Variations with the same canonical instruction (the L3 variants that change
only an object's model) are one meaning, and the earliest level's stands for the rest; several meanings
within `TIE_MARGIN` of the best are ambiguous and listed."""

from __future__ import annotations

import functools
import re
from dataclasses import dataclass

from ..errors import AmbiguousTaskError, UnknownTaskError
from .instruction_words import WEIGHTS, Word, kind_of, read, said_words, tokens, vocabulary_words
from .registry import all_variations, level_of, make_task

# Recall counts more than precision: people leave out what the template says (the base of the button, the
# target) more often than they add to it.
BETA = 2.0
# Fits closer than this to the best one are as good as it: the text does not choose between them.
TIE_MARGIN = 0.05
# A best fit whose instructions explain less of the text than this (words no instruction uses count
# against it) is no fit: "close the navy drawer" is neither the drawer nor the navy button.
MIN_EXPLAINED = 0.6
_LEVEL_ORDER = ("train", "l2", "l3", "l4", "other")
# Words that say the opposite of each other: a variation whose instructions say one side and never the other
# does not fit a text that says the other ("close the top drawer" is not open_drawer+2)
OPPOSITES = ((frozenset({"open", "unclose", "unlatch"}), frozenset({"close", "shut", "seal"})),
             (frozenset({"on"}), frozenset({"off"})),
             (frozenset({"screw"}), frozenset({"unscrew"})),
             (frozenset({"in", "into", "back"}), frozenset({"out"})),
             (frozenset({"up", "raise", "lift"}), frozenset({"down", "lower"})))
# Words that negate what follows: such a text says what not to do, which no task is
NEGATIONS = frozenset({"not", "never", "don", "dont", "avoid", "without"})


@dataclass(frozen=True)
class Phrasing:
    """One instruction of a variation: the concepts it says, the word it says each with, and each one's
    weight."""

    text: str
    words: dict[str, str]  # concept -> the instruction's word for it
    weights: dict[str, float]
    key: str  # its words, for recognising the instruction typed as it is written

    @property
    def weight(self) -> float:
        return sum(self.weights.values())


@dataclass(frozen=True)
class VariationWords:
    variation: str
    level: str
    phrasings: tuple[Phrasing, ...]

    @property
    def canonical(self) -> str:
        return self.phrasings[0].text

    @functools.cached_property
    def concepts(self) -> frozenset[str]:
        return frozenset(c for p in self.phrasings for c in p.words)


@dataclass(frozen=True)
class Fit:
    entry: VariationWords
    score: float
    phrasing: Phrasing


@dataclass(frozen=True)
class Resolution:
    """The variation a text was matched to, and why."""

    text: str
    variation: str
    instruction: str  # its instruction that fits the text best
    matched: tuple[str, ...]  # the text's words that fit, as "typed" or "typed=instruction's word"
    unmatched: tuple[str, ...] = ()  # words other variations' instructions use, but not its
    ignored: tuple[str, ...] = ()  # words no instruction uses
    corrected: tuple[str, ...] = ()  # misspellings read as a known word, "drawr=drawer"
    twins: tuple[str, ...] = ()  # variations the same words fit as well (same canonical instruction)
    free_text: bool = True  # False: a bare task name, whose scene's own instruction the policy is told

    def explain(self) -> str:
        why = f"{self.variation} (\"{self.instruction}\"): matched {', '.join(self.matched)}"
        if self.unmatched:
            why += f"; not in its instructions: {', '.join(self.unmatched)}"
        if self.corrected:
            why += f"; read {', '.join(self.corrected)}"
        if self.ignored:
            why += f"; ignored {', '.join(self.ignored)}"
        if self.twins:
            why += f"; the same words fit {', '.join(self.twins)} (give the id to run one of them)"
        return why


def _key(text: str) -> str:
    return " ".join(tokens(text))


@functools.lru_cache(maxsize=1)
def _known_words() -> frozenset[str]:
    return frozenset(w for vid in all_variations() for text in make_task(vid).instructions() for w in tokens(text))


@functools.lru_cache(maxsize=1)
def _index() -> tuple[VariationWords, ...]:
    known = _known_words()
    entries = []
    for vid in all_variations():
        phrasings = []
        for text in make_task(vid).instructions():
            words, _ = read(text, known)
            said: dict[str, str] = {}
            for w in words:
                for concept, sure in w.meanings:
                    if sure == 1.0:  # what the instruction says itself, not a near meaning of its words
                        said.setdefault(concept, w.typed)
            phrasings.append(Phrasing(text, said, {c: WEIGHTS[kind_of(c)] for c in said}, _key(text)))
        entries.append(VariationWords(vid, level_of(vid), tuple(phrasings)))
    return tuple(entries)


def _f_score(precision: float, recall: float) -> float:
    denominator = BETA ** 2 * precision + recall
    return (1 + BETA ** 2) * precision * recall / denominator if denominator else 0.0


def _fit(words: list[Word], entry: VariationWords) -> Fit:
    """How well a variation fits the words: as well as its best instruction, where the words its other
    instructions use count half (a person may mix two wordings, but one wording that says it all fits
    better than a list that happens to name the object)."""
    total = sum(w.weight for w in words)
    surely: dict[str, float] = {}  # concept -> how surely the text says it
    for w in words:
        for concept, sure in w.meanings:
            surely[concept] = max(surely.get(concept, 0.0), sure)
    recall_any = sum(w.weight * w.credit(entry.concepts) for w in words) / total
    best = None
    for phrasing in entry.phrasings:
        recall = (sum(w.weight * w.credit(phrasing.words) for w in words) / total + recall_any) / 2
        precision = sum(weight * surely.get(c, 0.0) for c, weight in phrasing.weights.items()) / phrasing.weight
        fit = Fit(entry, _f_score(precision, recall), phrasing)
        if best is None or fit.score > best.score:
            best = fit
    return best


def _typos(a: str, b: str) -> int:
    """Edits (a letter added, dropped, changed, or two swapped) that turn `a` into `b`."""
    previous, row = None, list(range(len(b) + 1))
    for i, ca in enumerate(a, 1):
        current = [i] + [0] * len(b)
        for j, cb in enumerate(b, 1):
            current[j] = min(row[j] + 1, current[j - 1] + 1, row[j - 1] + (ca != cb))
            if previous is not None and i > 1 and j > 1 and ca == b[j - 2] and a[i - 2] == cb:
                current[j] = min(current[j], previous[j - 2] + 1)
        previous, row = row, current
    return row[-1]


def _correct_spelling(text: str, unknown: list[str]) -> tuple[str, list[str]]:
    """`text` with each unknown word read as the one known word it is a typo of: one edit away for five to
    seven letters, two from eight; a four-letter word only with two letters swapped or one left out (one
    edit turns "wash" into "cash"). A typo of several known words is left unknown, unless only one of them
    is the instructions' own ("drawr": drawer, not draw)."""
    targets = vocabulary_words() | {w for w in _known_words() if len(w) > 3}
    corrected = []
    for word in dict.fromkeys(unknown):
        if len(word) < 4:
            continue
        allowed = 2 if len(word) >= 8 else 1
        near = {t: _typos(word, t) for t in targets if abs(len(t) - len(word)) <= allowed}
        if len(word) == 4:
            near = {t: d for t, d in near.items() if len(t) == 5 or sorted(t) == sorted(word)}
        best = min(near.values(), default=allowed + 1)
        closest = [t for t, d in near.items() if d == best]
        if len(closest) > 1:
            closest = [t for t in closest if t in _known_words()]
        if best <= allowed and len(closest) == 1:
            text = re.sub(rf"\b{re.escape(word)}\b", closest[0], text, flags=re.IGNORECASE)
            corrected.append(f"{word}={closest[0]}")
    return text, corrected


def _describe(fit: Fit) -> str:
    return f"{fit.entry.variation} (\"{fit.entry.canonical}\")"


def _matched(words: list[Word], fit: Fit) -> tuple[str, ...]:
    out = []
    for w in words:
        concepts = [c for c, _ in w.meanings if c in fit.entry.concepts]
        if not concepts:
            continue
        concept = max(concepts, key=lambda c: dict(w.meanings)[c])
        said = fit.phrasing.words.get(concept) or next(p.words[concept] for p in fit.entry.phrasings
                                                        if concept in p.words)
        out.append(w.typed if said == w.typed else f"{w.typed}={said}")
    return tuple(out)


def _opposed(text_words: set[str], entry: VariationWords) -> str | None:
    """The text's word that its opposite in all of `entry`'s instructions contradicts, or None."""
    said = [said_words(p.text) for p in entry.phrasings]
    for side, other in OPPOSITES + tuple((b, a) for a, b in OPPOSITES):
        typed = text_words & side
        if typed and any(words & other for words in said) and not any(words & side for words in said):
            return sorted(typed)[0]
    return None


def _earliest(fits: list[Fit]) -> Fit:
    return min(fits, key=lambda f: _LEVEL_ORDER.index(f.entry.level))


def resolve_instruction(text: str) -> Resolution:
    """The variation `text` means. Raises AmbiguousTaskError (listing the candidates) when several different
    variations fit it equally, UnknownTaskError when none does."""
    shown = " ".join(text.split())
    if not shown:
        raise UnknownTaskError("an empty task; give a variation id, a task name or an instruction")
    key = _key(text)
    exact = [e for e in _index() if any(p.key == key for p in e.phrasings)]
    if exact and len({e.canonical for e in exact}) == 1:  # a variation's own instruction, as written
        chosen = min(exact, key=lambda e: _LEVEL_ORDER.index(e.level))
        return Resolution(text=shown, variation=chosen.variation, instruction=shown, matched=("the whole instruction",),
                          twins=tuple(e.variation for e in exact if e is not chosen))
    negated = sorted(set(tokens(text)) & NEGATIONS)
    if negated:
        raise UnknownTaskError(f"{shown!r} says what not to do ({', '.join(negated)}); give the task to do")
    words, unknown = read(text, _known_words())
    fixed, corrected = _correct_spelling(text, unknown)
    if corrected:
        words, unknown = read(fixed, _known_words())
    unique = list({w.meanings: w for w in words}.values())
    unknown = list(dict.fromkeys(unknown))
    if not unique:
        raise UnknownTaskError(f"no task's instructions use any word of {shown!r}; `clap tasks` lists the "
                               "variations and their instructions")
    fits = sorted((_fit(unique, e) for e in _index()), key=lambda f: -f.score)
    typed = said_words(fixed)
    opposed = {f.entry.variation: word for f in fits if (word := _opposed(typed, f.entry)) is not None}
    if fits[0].entry.variation in opposed:
        closest = fits[0]
        fits = [f for f in fits if f.entry.variation not in opposed]
        if not fits or fits[0].score < closest.score / 2:
            raise UnknownTaskError(f"{shown!r} says {opposed[closest.entry.variation]!r}, the opposite of the closest "
                                   f"variation, {_describe(closest)}, and no other fits; `clap tasks` lists them")
    best = fits[0]
    contenders = [f for f in fits if f.score >= best.score - TIE_MARGIN]
    meanings: dict[str, list[Fit]] = {}
    for fit in contenders:
        meanings.setdefault(fit.entry.canonical, []).append(fit)
    explained = (sum(w.weight * w.credit(best.entry.concepts) for w in unique)
                 / (sum(w.weight for w in unique) + len(unknown)))
    ignored = f" (ignored: {', '.join(unknown)})" if unknown else ""
    if explained < MIN_EXPLAINED:
        raise UnknownTaskError(f"no variation clearly fits {shown!r}{ignored}: the closest, {_describe(best)}, "
                               f"explains {explained:.0%} of it; `clap tasks` lists the variations")
    if len(meanings) > 1:
        candidates = [_earliest(group) for group in meanings.values()]
        raise AmbiguousTaskError(
            f"{shown!r} fits {len(candidates)} variations equally well; did you mean "
            + ", ".join(map(_describe, candidates[:8]))
            + (f" or {len(candidates) - 8} more" if len(candidates) > 8 else "")
            + f"?{ignored} Say which (a colour, a position, an object) or give the id",
            candidates=tuple(f.entry.variation for f in candidates))
    group = meanings[best.entry.canonical]
    chosen = _earliest(group)
    return Resolution(text=shown, variation=chosen.entry.variation, instruction=chosen.phrasing.text,
                      matched=_matched(unique, chosen),
                      unmatched=tuple(w.typed for w in unique if not w.credit(chosen.entry.concepts)),
                      ignored=tuple(unknown),
                      corrected=tuple(corrected),
                      twins=tuple(f.entry.variation for f in group if f is not chosen))
