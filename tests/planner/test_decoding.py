"""Constrained decoding: every answer parses, whatever the model; forced text costs no forward pass; a
pointer's answer says how sure each point is; the session follows the plan through paraphrases, lifts its
keypoint by the pointer's spread and reads what a user has."""

import pytest
import torch

from clap_core.data.trajectories import INITIAL_STEP
from clap_core.errors import UsageError
from clap_core.geometry import Views, point_from_pixels
from clap_core.planner import Planner, PlannerConfig, prompts
from clap_core.planner.decoding import Decoder, check_decoding
from clap_core.planner.model import build_tiny
from clap_core.planner.prompts import Conversation
from clap_core.planner.session import plan_position
from clap_core.sim.cameras import CameraConfig
from clap_core.tasks.env import EnvConfig, TaskEnv

from .conftest import IMAGE_SIZE


@pytest.fixture(scope="module")
def untrained(processor):
    """An untrained tiny planner with a pointer head: what it writes is noise, which the grammar must shape."""
    config = PlannerConfig(image_size=IMAGE_SIZE, pointer_head=True)
    return Planner(build_tiny(processor, seed=5, image_size=IMAGE_SIZE, pointer=True), processor, config)


def _conversations():
    views = torch.rand(3, 3, IMAGE_SIZE, IMAGE_SIZE, generator=torch.Generator().manual_seed(0))
    options = PlannerConfig().prompt_options
    return {"plan": Conversation("plan", prompts.round1_prompt("push the red button", INITIAL_STEP, options), ""),
            "step": Conversation("step", prompts.round2_prompt("push the red button", ["move above the red button"],
                                                               INITIAL_STEP, options), "", images=views),
            "objects": Conversation("objects", prompts.objects_prompt(["red button"]), "", images=views)}


@pytest.mark.parametrize("seed", [0, 1])
def test_grammar_answers_of_an_untrained_model_always_parse(untrained, seed):
    options = untrained.config.prompt_options
    for kind, conv in _conversations().items():
        answer = untrained.decoder.answer(conv, sample=True, seed=seed)
        if kind == "plan":
            assert 1 <= len(prompts.parse_plan(answer.text)) <= 10
        elif kind == "objects":
            prompts.parse_objects(answer.text, IMAGE_SIZE)
        else:
            parsed = prompts.parse_round2(answer.text, IMAGE_SIZE, options)
            assert parsed.step and parsed.keypoint_pixels.shape == (3, 2)
        assert answer.text.isascii()
        # the keys, punctuation and the pointer's digits come with the token before them: fewer forwards
        # than the answer has tokens
        assert answer.forwards < len(untrained.encoder.tokenizer(answer.text)["input_ids"])


def test_prompt_lookup_drafts_change_no_greedy_answer_and_save_forwards(untrained):
    plain = Decoder.for_config(untrained.model, untrained.encoder, untrained.config)
    plain.draft_tokens = 0
    saved = 0
    for conv in _conversations().values():
        drafted, alone = untrained.decoder.answer(conv), plain.answer(conv)
        assert drafted.text == alone.text and drafted.tokens == alone.tokens
        assert drafted.forwards <= alone.forwards
        saved += alone.forwards - drafted.forwards
    assert saved > 0  # even an untrained model repeats itself: its own earlier tokens are drafts too


def test_a_step_answers_forced_opening_rides_on_the_prefill_and_its_forced_close_costs_no_forward(untrained):
    fed, vlm = [], untrained.model.vlm
    tokenizer = untrained.encoder.tokenizer

    def recording(*args, **kwargs):
        fed.append(tokenizer.decode(kwargs["input_ids"][0]))
        return forward(*args, **kwargs)

    forward, vlm.forward = vlm.forward, recording
    try:
        answer = untrained.decoder.answer(_conversations()["step"])
    finally:
        vlm.forward = forward
    assert answer.forwards == len(fed)
    assert fed[0].endswith('<|im_start|>assistant\n{"objects')  # the prompt and the answer's opening
    # the last forward reads the keypoint's query (the token before its first digit); its digits and the
    # closing ']]}' are written without one
    assert fed[-1].endswith('"keypoint":[[') and answer.text.endswith("]]}")
    prompts.parse_round2(answer.text, IMAGE_SIZE, untrained.config.prompt_options)


def test_a_name_begun_without_the_prompts_space_is_drafted_from_the_prompts_words(untrained):
    decoder, tokenizer = untrained.decoder, untrained.encoder.tokenizer
    text = '{"objects":{"j'
    answer = tokenizer(text, add_special_tokens=False)["input_ids"]
    draft = decoder._word_draft(answer, text, "close the jar with the red lid, then stop")
    assert tokenizer.decode(answer + draft).startswith('{"objects":{"jar with the')
    assert decoder._word_draft(answer, text, "open the drawer") == []  # no word of the prompt starts so


def test_the_same_seed_gives_the_same_answer(untrained):
    conv = _conversations()["step"]
    assert untrained.decoder.answer(conv, sample=True, seed=4).text == untrained.decoder.answer(conv, sample=True, seed=4).text


def test_free_decoding_is_plain_generation_and_a_bad_decoding_a_usage_error(untrained):
    free = Decoder(untrained.model, untrained.encoder, IMAGE_SIZE, untrained.config.prompt_options, "free",
                   max_new_tokens=12)
    answer = free.answer(_conversations()["plan"])
    assert answer.tokens == 12 and answer.text == answer.generated  # no point value: nothing rewritten
    with pytest.raises(UsageError, match="grammar, free"):
        check_decoding("beam")


@pytest.mark.parametrize("decoding", ["grammar", "free"])
def test_a_pointer_answer_says_how_sure_each_of_its_points_is(untrained, decoding):
    decoder = Decoder.for_config(untrained.model, untrained.encoder, untrained.config, decoding)
    answer = decoder.answer(_conversations()["step"])
    keys = prompts.point_keys(answer.text)
    assert keys[-1:] == ["keypoint"] or decoding == "free"  # the grammar always ends on the keypoint
    assert len(answer.spreads) == len(keys) and all(s.shape == (3, 2) and bool((s > 0).all()) for s in answer.spreads)
    assert list(answer.spread_by_key()) == list(dict.fromkeys(keys))


def test_the_sessions_keypoint_weighs_each_view_by_the_pointers_spread(untrained):
    rgb = _conversations()["step"].images
    r = IMAGE_SIZE
    views = Views(rgb, torch.zeros(3, 3, r, r), torch.zeros(3, r, r), torch.ones(3, r, r, dtype=torch.bool))
    out = untrained.session("push the red button").step(views)
    assert out.error is None and out.keypoint_spread.shape == (3, 2)
    assert torch.equal(out.keypoint, point_from_pixels(out.keypoint_pixels, untrained.geometry,
                                                       spread=out.keypoint_spread))


def test_the_plan_step_a_paraphrase_stands_for():
    plan = ["move above the red button", "press the red button down", "lift the gripper up"]
    assert plan_position("press down the red button", plan) == 1
    assert plan_position("lift the gripper up", plan) == 2
    assert plan_position("raise the gripper", plan) == 2  # a paraphrased last step still ends the sub-task
    assert plan_position("open the drawer", plan) is None


def test_a_session_reads_a_live_observation_and_names_what_it_accepts(untrained):
    env = TaskEnv("push_button+0", EnvConfig(cameras=CameraConfig(64)))
    try:
        env.reset(0)
        session = untrained.session("push the maroon button")
        out = session.step(env.observe())
    finally:
        env.close()
    assert out.error is None and out.planned and out.keypoint.shape == (3,) and out.forwards >= 2
    with pytest.raises(UsageError, match="Observation.*Views"):
        session.step(torch.zeros(3, 3, IMAGE_SIZE, IMAGE_SIZE))
