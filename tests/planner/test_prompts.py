import itertools

import pytest
import torch

from clap_core.planner import prompts
from clap_core.planner.prompts import MalformedOutputError, PixelOffImageError, PromptOptions

OBJECTS = {"the maroon button": [[94, 144], [94, 153], [79, 153]], "the top drawer": [[0, 223], [5, 6], [7, 8]]}
KEYPOINT = [[94, 144], [94, 135], [79, 135]]
PLAN = ["move above the maroon button", "press the maroon button down"]


@pytest.mark.parametrize("last_step, reason_plan, reason_objects", list(itertools.product([True, False], repeat=3)))
def test_round2_renders_and_parses_back_under_every_switch(last_step, reason_plan, reason_objects):
    options = PromptOptions(last_step, reason_plan, reason_objects)
    prompt = prompts.round2_prompt("press the maroon button", PLAN, "move above the maroon button", options)
    assert ("Plan: " in prompt) == reason_plan and ("Task: press" in prompt) == (not reason_plan)
    assert ("Previous step: move above" in prompt) == last_step and ("objects" in prompt) == reason_objects
    answer = prompts.round2_answer(OBJECTS, PLAN[1], KEYPOINT, options)
    parsed = prompts.parse_round2(answer, 224, options)
    assert parsed.step == PLAN[1] and parsed.keypoint_pixels.tolist() == KEYPOINT
    assert {k: v.tolist() for k, v in parsed.objects.items()} == (OBJECTS if reason_objects else {})


def test_round1_and_object_answers_parse_back():
    assert prompts.parse_plan(prompts.round1_answer(PLAN)) == PLAN
    for options in (PromptOptions(), PromptOptions(last_step=False)):
        prompt = prompts.round1_prompt("press the maroon button", "the robot is currently at the initial state", options)
        assert ("current sub-task" in prompt) == options.last_step
    parsed = prompts.parse_objects(prompts.objects_answer(OBJECTS), 224)
    assert {k: v.tolist() for k, v in parsed.items()} == OBJECTS
    assert '"the maroon button"' in prompts.objects_prompt(list(OBJECTS))


def test_pixels_round_to_the_pixel_they_fall_in():
    assert prompts.pixel_list(torch.tensor([[1.49, 2.5], [-0.4, 3.0], [7.51, 0.0]])) == [[1, 3], [0, 3], [8, 0]]


@pytest.mark.parametrize("raw, error", [
    ('{"step":"x","keypoint":[[1,2],[3,4],[5,6]]', MalformedOutputError),  # truncated
    ("dle`dle`", MalformedOutputError),  # not JSON
    ('{"step":"x","keypoint":[[1,2],[3,4]]}', MalformedOutputError),  # two views
    ('{"step":"x","keypoint":[[1,2],[3,4],[5,6.5]]}', MalformedOutputError),  # a fraction
    ('{"step":"x","keypoint":[[1,2],[3,4],[5,true]]}', MalformedOutputError),  # a bool is no pixel
    ('{"step":"","keypoint":[[1,2],[3,4],[5,6]]}', MalformedOutputError),  # empty step
    ('{"keypoint":[[1,2],[3,4],[5,6]],"step":"x"}', MalformedOutputError),  # keys out of order
    ('{"step":"x","keypoint":[[1,2],[3,4],[5,6]],"more":1}', MalformedOutputError),  # an extra key
    ('["step"]', MalformedOutputError),  # not an object
    ('{"step":"x","keypoint":[[1,2],[3,4],[5,224]]}', PixelOffImageError),
    ('{"step":"x","keypoint":[[-1,2],[3,4],[5,6]]}', PixelOffImageError),
])
def test_malformed_output_is_a_typed_error_carrying_the_raw_text(raw, error):
    with pytest.raises(error) as caught:
        prompts.parse_round2(raw, 224, PromptOptions(reason_objects=False))
    assert caught.value.raw == raw and isinstance(caught.value, prompts.PlannerOutputError)


@pytest.mark.parametrize("raw", ['{"plan":[]}', '{"plan":"a"}', '{"plan":["a",3]}', '{"plan":["a"]} extra', ""])
def test_malformed_plans_are_typed_errors(raw):
    with pytest.raises(MalformedOutputError) as caught:
        prompts.parse_plan(raw)
    assert caught.value.raw == raw


def test_objects_off_the_image_are_typed_errors():
    with pytest.raises(PixelOffImageError):
        prompts.parse_objects('{"objects":{"a cup":[[1,2],[3,4],[5,300]]}}', 224)
    with pytest.raises(MalformedOutputError):
        prompts.parse_objects('{"objects":[[1,2],[3,4],[5,6]]}', 224)
