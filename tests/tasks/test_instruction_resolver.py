"""The free-text resolver: paraphrases a person would type reach the variation they mean, text that several
variations fit equally is refused with the candidates, and text no instruction uses is a clear error."""

import re

import pytest

from clap_core.errors import AmbiguousTaskError, UnknownTaskError
from clap_core.tasks.colors import COLORS, EXTRA_COLORS
from clap_core.tasks.instruction_resolver import _index, resolve_instruction
from clap_core.tasks.instruction_words import COLOUR_WORDS
from clap_core.tasks.registry import level_of, resolve

# Written as a user would type them, one or more per task family and every level; not the task files'
# templates (those are checked separately below).
PARAPHRASES = [
    # L1 (train)
    ("hit the dark red button", "push_button+0"),
    ("push the button that is navy blue", "push_button+3"),
    ("tap the yellow button", "push_button+4"),
    ("could you press the yellow button?", "push_button+4"),
    ("grab the red cube and raise it up to the ball", "pick_and_lift+0"),
    ("lift the lime green block to the target sphere", "pick_and_lift+2"),
    ("pick the cyan cube up", "pick_and_lift+7"),
    ("lift up the magenta mug", "pick_up_cup+8"),
    ("grab the silver cup off the table", "pick_up_cup+9"),
    ("take the orange cup", "pick_up_cup+11"),
    ("shove the block onto the green spot", "slide_block_to_color_target+0"),
    ("slide the cube over to the blue square", "slide_block_to_color_target+1"),
    ("using the stick, pull the cube to the teal square", "reach_and_drag+14"),
    ("drag the block onto the black target using the stick", "reach_and_drag+18"),
    ("put the lid on the azure jar", "close_jar+15"),
    ("screw the cap onto the violet jar", "close_jar+16"),
    ("screw the rose bulb into the lamp", "light_bulb_in+17"),
    ("put the light bulb from the white stand in the lamp", "light_bulb_in+19"),
    ("close the refrigerator", "close_fridge+0"),
    ("shut the laptop screen", "close_laptop_lid+0"),
    ("close the microwave oven door", "close_microwave+0"),
    ("swing the door open", "open_door+0"),
    ("lift the box lid", "open_box+0"),
    ("pull open the lowest drawer", "open_drawer+0"),
    ("open the uppermost drawer", "open_drawer+2"),
    ("please open the top drawer", "open_drawer+2"),
    ("stack two grey cubes on the target", "stack_blocks+30"),
    ("build a tower of two olive blocks", "stack_blocks+36"),
    ("put 2 purple cubes on top of each other", "stack_blocks+39"),
    ("put the box of crackers in the cupboard", "put_groceries_in_cupboard+0"),
    ("place the soup tin in the cabinet", "put_groceries_in_cupboard+3"),
    ("put the cash on the bottom shelf of the safe", "put_money_in_safe+0"),
    ("put the money in the safe's middle shelf", "put_money_in_safe+1"),
    # L2
    ("press the light blue button", "push_button+13"),
    ("push the pink button", "push_button+15"),
    ("press the white button", "push_button+17"),
    ("pick up the teal cube and lift it to the target", "pick_and_lift+14"),
    ("lift the purple block to the sphere", "pick_and_lift+16"),
    ("raise the black block up to the target", "pick_and_lift+18"),
    ("grab the grey cup", "pick_up_cup+10"),
    ("lift the olive mug", "pick_up_cup+12"),
    ("take the purple mug off the table", "pick_up_cup+13"),
    ("stack a pair of magenta blocks on the target", "stack_blocks+24"),
    ("put two silver cubes on the green square, one on the other", "stack_blocks+27"),
    ("stack the orange blocks", "stack_blocks+33"),
    ("push the block to the pink target", "slide_block_to_color_target+2"),
    ("slide the block onto the yellow spot", "slide_block_to_color_target+3"),
    ("use the stick to pull the cube onto the navy square", "reach_and_drag+5"),
    ("drag the cube to the cyan target with the rod", "reach_and_drag+7"),
    ("screw the lid onto the green jar", "close_jar+3"),
    ("cap the blue jar", "close_jar+4"),
    ("screw in the dark red light bulb", "light_bulb_in+1"),
    ("put the bulb from the lime holder into the lamp", "light_bulb_in+2"),
    ("put the mustard in the cupboard", "put_groceries_in_cupboard+7"),
    ("place the sugar box in the cupboard", "put_groceries_in_cupboard+8"),
    ("put the cube in the safe on the lowest shelf", "put_cube_in_safe+0"),
    ("turn the light on", "lamp_on+0"),
    ("pick up the red cylinder and lift it to the target", "pick_and_lift_cylinder+0"),
    ("lift the star to the target", "pick_and_lift_star+0"),
    ("grab the moon and raise it", "pick_and_lift_moon+0"),
    ("pick up the rubber duck", "pick_and_lift_toy+0"),
    # L3
    ("open the second drawer from the bottom of the tall cabinet", "open_drawer_long+1"),
    ("open the lower middle drawer of the tall cabinet", "open_drawer_long+1"),
    ("open the upper middle drawer of the four", "open_drawer_long+2"),
    ("open the top drawer of the tall chest", "open_drawer_long+3"),
    ("raise the toilet seat", "toilet_seat_up+0"),
    ("close the barbecue lid", "close_grill+0"),
    ("shut the door", "close_door+0"),
    ("close the lid of the box", "close_box+0"),
    ("push the bottom drawer closed", "close_drawer+0"),
    ("open the refrigerator door", "open_fridge+0"),
    ("open up the laptop", "open_laptop_lid+0"),
    ("open the microwave door", "open_microwave+0"),
    ("slide the centre drawer out", "open_drawer+1"),
    ("put the money on the top shelf of the safe", "put_money_in_safe+2"),
    # L4
    ("press the navy button and then the teal one", "push_buttons4+1"),
    ("push green, then yellow, then pink buttons", "push_buttons4+2"),
    ("press maroon, blue, orange and magenta buttons in order", "push_buttons4+3"),
    ("build a tower of orange, grey, lime and rose blocks", "tower4+1"),
    ("stack white, teal and blue cubes into a tower", "tower4+3"),
    ("put the other cups into the red cup", "stack_cups+0"),
    ("stack all the cups on the green one", "stack_cups+3"),
    ("open the bottom drawer and put the block, cylinder and moon in it", "put_items_in_drawer+0"),
    ("put the block, cylinder and moon in the top drawer", "put_items_in_drawer+2"),
    ("put the block, the moon and the cylinder in the middle drawer", "put_items_in_drawer+4"),
    ("take both shoes out of the shoe box", "take_shoes_out_of_box+0"),
    ("put all the groceries away in the cupboard", "put_all_groceries_in_cupboard+0"),
    # a second set, written once the rules above were fixed and scored before any change (39 of 40: "close
    # the open box" was ambiguous until open after an article was read as the box's state)
    ("press down on the maroon coloured button", "push_button+0"),
    ("push the yellow one", "push_button+4"),
    ("I want you to press the navy button", "push_button+3"),
    ("pick up the red cube and hold it at the target", "pick_and_lift+0"),
    ("grasp the lime cube and lift it to the sphere", "pick_and_lift+2"),
    ("lift the silver cup", "pick_up_cup+9"),
    ("grab the magenta cup and raise it", "pick_up_cup+8"),
    ("move the block to the blue target", "slide_block_to_color_target+1"),
    ("with the stick drag the cube to the black square", "reach_and_drag+18"),
    ("twist the lid onto the azure jar", "close_jar+15"),
    ("put the white light bulb into the lamp", "light_bulb_in+19"),
    ("shut the microwave", "close_microwave+0"),
    ("close the laptop", "close_laptop_lid+0"),
    ("open the door of the room", "open_door+0"),
    ("open the bottommost drawer", "open_drawer+0"),
    ("stack two purple blocks", "stack_blocks+39"),
    ("put the soup in the cupboard", "put_groceries_in_cupboard+3"),
    ("stash the money on the middle shelf", "put_money_in_safe+1"),
    ("press the rose button", "push_button+15"),
    ("pick the black cube up and lift it to the target", "pick_and_lift+18"),
    ("stack 2 silver cubes", "stack_blocks+27"),
    ("slide the block onto the yellow square", "slide_block_to_color_target+3"),
    ("close the blue jar with its lid", "close_jar+4"),
    ("switch on the desk lamp", "lamp_on+0"),
    ("pick up the star", "pick_and_lift_star+0"),
    ("lift the red toy duck to the target", "pick_and_lift_toy+0"),
    ("put the sugar in the cupboard", "put_groceries_in_cupboard+8"),
    ("put the toilet seat up", "toilet_seat_up+0"),
    ("shut the grill", "close_grill+0"),
    ("close the open box", "close_box+0"),
    ("shut the lowest drawer", "close_drawer+0"),
    ("pull the fridge open", "open_fridge+0"),
    ("lift the laptop lid", "open_laptop_lid+0"),
    ("put the cash on the top shelf", "put_money_in_safe+2"),
    ("open the top drawer of the four", "open_drawer_long+3"),
    ("press the green, yellow and rose buttons in that order", "push_buttons4+2"),
    ("press navy then teal", "push_buttons4+1"),
    ("stack the cups inside the green cup", "stack_cups+3"),
    ("take the shoes out", "take_shoes_out_of_box+0"),
    ("put every grocery item in the cupboard", "put_all_groceries_in_cupboard+0"),
]


def test_paraphrases_cover_every_level():
    assert {level_of(want) for _, want in PARAPHRASES} == {"train", "l2", "l3", "l4"}


@pytest.mark.parametrize("text, intended", PARAPHRASES, ids=[t for t, _ in PARAPHRASES])
def test_paraphrase_resolves_to_the_intended_variation(text, intended):
    assert resolve(text) == intended


def test_every_instruction_of_every_variation_resolves_to_it():
    # variations sharing a canonical instruction (L3 object variants) cannot be told apart by words: the
    # earliest level's stands for them, and the others are named as twins
    for entry in _index():
        for phrasing in entry.phrasings:
            got = resolve_instruction(phrasing.text)
            assert entry.variation in (got.variation, *got.twins), (phrasing.text, got)


def test_the_choice_says_which_words_matched_and_what_else_fits():
    got = resolve_instruction("pull open the lowest drawer")
    assert got.variation == "open_drawer+0"
    assert "lowest=bottom" in got.matched and "pull" in got.matched
    assert set(got.twins) == {"open_drawer2+0", "open_drawer3+0", "open_drawer_long+0"}
    assert "lowest=bottom" in got.explain() and "open_drawer2+0" in got.explain()


def test_a_colour_named_differently_reaches_the_palette_entry():
    assert resolve_instruction("grab the grey mug").matched == ("grab=pick", "grey=gray", "mug=cup")
    assert resolve("press the dark blue button") == "push_button+3"  # navy


def test_colour_words_name_palette_entries():
    palette = set(COLORS) | set(EXTRA_COLORS)
    assert {entry for meanings in COLOUR_WORDS.values() for entry in meanings} <= palette
    assert palette <= set(COLOUR_WORDS)


def test_typos_are_read_as_the_word_they_miss():
    got = resolve_instruction("opne the top drawr")
    assert got.variation == "open_drawer+2"
    assert set(got.corrected) == {"opne=open", "drawr=drawer"}


@pytest.mark.parametrize("text, candidates", [
    ("pick up the cup", {f"pick_up_cup+{v}" for v in (8, 9, 10, 11, 12, 13)}),
    ("press the blue button", {"push_button+3", "push_button+13", "push_buttons4+3"}),  # navy, azure, the sequence
    ("open the drawer", {"open_drawer+0", "open_drawer+1", "open_drawer+2",  # and the two of four's middles
                         "open_drawer_long+1", "open_drawer_long+2"}),
])
def test_text_several_variations_fit_equally_lists_them(text, candidates):
    with pytest.raises(AmbiguousTaskError, match="did you mean") as info:
        resolve(text)
    assert set(info.value.candidates) == candidates
    assert info.value.exit_code == 2
    assert all(c in str(info.value) for c in candidates)


@pytest.mark.parametrize("text, message", [
    ("asdf qwerty", "no task's instructions use any word of 'asdf qwerty'"),
    ("   ", "an empty task"),
    ("open the elephant", "no variation clearly fits 'open the elephant' (ignored: elephant)"),
    ("close the navy drawer", "no variation clearly fits"),  # neither the drawer nor the navy button
])
def test_text_no_variation_fits_is_a_usage_error(text, message):
    with pytest.raises(UnknownTaskError, match=re.escape(message)) as info:
        resolve(text)
    assert info.value.exit_code == 2


@pytest.mark.parametrize("text, not_run", [
    ("close the top drawer", "open_drawer+2"), ("turn off the lamp", "lamp_on+0"),
    ("unscrew the white light bulb", "light_bulb_in+19"), ("put the shoes back in the box", "take_shoes_out_of_box+0"),
    ("put the toilet seat down", "toilet_seat_up+0"),
])
def test_text_that_says_the_opposite_of_a_variation_never_runs_it(text, not_run):
    try:
        chosen = resolve(text)
    except UnknownTaskError as e:
        assert e.exit_code == 2
    else:
        assert chosen != not_run


@pytest.mark.parametrize("text", ["don't open the top drawer", "never open the top drawer", "do not push the button"])
def test_text_that_says_what_not_to_do_is_refused(text):
    with pytest.raises(UnknownTaskError, match="says what not to do"):
        resolve(text)


def test_an_opposite_within_the_benchmark_is_its_own_task():
    assert resolve("close the drawer at the bottom") == "close_drawer+0"


@pytest.mark.parametrize("name", ["push button", "push buttons", "push_button"])
def test_a_bare_task_name_runs_its_first_variation_and_says_which_and_what_else(name):
    from clap_core.tasks.registry import resolve_with_reason

    variation, reason = resolve_with_reason(name)
    assert variation == "push_button+0" and not reason.free_text
    assert "push_button+3" in reason.twins and "first variation" in reason.explain()
