"""The clean protocol: nothing a from-scratch planner is trained on (the grounding corpus, the tokenizer's text,
the plan recolouring) comes from a test level."""

import pytest

from clap_core.data.language_plans import held_out_colours, recolour_choices
from clap_core.planner.model import tiny_corpus
from clap_core.tasks.levels import L2, L3, L4, TRAIN
from clap_core.tasks.object_library import CORPUS, KINDS, corpus_names
from clap_core.tasks.registry import make_task
from clap_core.tasks.training_objects import (TRAINING_PAIRS, as_table, held_out_pairs, named_pairs, pairs_of,
                                              scene_pairs, training_colours, training_pairs)

pytestmark = pytest.mark.xdist_group("test_training_objects")  # building 1240 scenes: one worker, once


def test_the_written_training_pairs_are_what_the_training_scenes_hold():
    # a task that changes its colours or objects must update TRAINING_PAIRS (and the corpus with it); the
    # variations whose first scene names no colour (doors, drawers, groceries) are built once, not 40 times
    coloured = [v for v in TRAIN if scene_pairs([v], range(1))]
    assert as_table(scene_pairs(coloured)) == {t: list(c) for t, c in sorted(TRAINING_PAIRS.items())}


def test_names_become_template_and_colour():
    assert pairs_of(["olive cup", "button with the azure base"]) == {("{} cup", "olive"),
                                                                     ("button with the {} base", "azure")}
    assert named_pairs("l2") >= {("{} cup", "olive"), ("button with the {} base", "azure")}


def test_the_grounding_corpus_holds_training_pairs_only_and_no_held_out_pairing():
    corpus = {(KINDS[kind][1], colour) for kind, colours in CORPUS.items() for colour in colours}
    assert corpus <= training_pairs()
    assert not corpus & held_out_pairs()
    # what L2 holds out: the pairings, not the colours, which other training objects carry
    assert {("{} cup", "olive"), ("button with the {} base", "azure"), ("{} target", "pink")} <= held_out_pairs()
    assert {"olive", "azure"} <= training_colours() and "pink" not in training_colours()


def test_the_tiny_tokenizer_reads_no_test_level_text():
    corpus = "\n".join(tiny_corpus())
    for name in ("olive cup", "button with the azure base", "pink target"):
        assert name not in corpus
    training = {text for v in TRAIN for text in [*make_task(v).instructions(), *make_task(v).plan().steps]}
    test_only = {text for v in (*L2, *L3, *L4) for text in [*make_task(v).instructions(), *make_task(v).plan().steps]}
    lines = set(tiny_corpus())
    assert not (test_only - training) & lines
    assert set(corpus_names()) <= {template.format(c) for template, c in training_pairs()}


@pytest.mark.parametrize("task", sorted({v.partition("+")[0] for v in TRAIN}))
def test_plan_recolouring_draws_training_colours_and_never_a_colour_the_tasks_test_variations_name(task):
    choices = set(recolour_choices(task))
    assert choices <= training_colours() and "pink" not in choices
    assert not choices & held_out_colours(task)
