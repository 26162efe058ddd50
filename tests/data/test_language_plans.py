import numpy as np
from torch.utils.data import DataLoader

from clap_core.data.language_plans import (COLOUR_WORD, TEST_LEVELS, LanguagePlanDataset, collate_language_plans,
                                           held_out_colours, paraphrase_step, recolour)
from clap_core.tasks.levels import TRAIN
from clap_core.tasks.registry import is_implemented, level_variations, make_task


def test_every_training_variation_contributes_its_instructions_and_plan():
    ds = LanguagePlanDataset(plan_paraphrases=1)
    assert {s.variation for s in ds.samples} == set(TRAIN)
    task = make_task("open_drawer+2")
    canonical = [s for s in ds.samples if s.variation == "open_drawer+2" and not s.paraphrased]
    assert [s.instruction for s in canonical] == task.instructions()
    assert all(s.plan == task.plan().to_json() and s.source_levels == ("train",) for s in canonical)


def test_paraphrased_plans_keep_the_structure_and_the_object_words():
    ds = LanguagePlanDataset(plan_paraphrases=3, seed=1)
    for s in ds.samples:
        canonical = make_task(s.variation).plan().to_json()
        assert [len(sub) for sub in s.plan] == [len(sub) for sub in canonical]
    changed = [s for s in ds.samples if s.paraphrased and s.plan != make_task(s.variation).plan().to_json()]
    assert len(changed) > 0.8 * sum(s.paraphrased for s in ds.samples)


def test_colour_words_survive_paraphrase():
    rng = np.random.default_rng(0)
    for _ in range(50):
        assert "navy button" in paraphrase_step("press the navy button down", rng)


def test_same_seed_same_samples_and_batches():
    a, b = LanguagePlanDataset(seed=7), LanguagePlanDataset(seed=7)
    assert a.samples == b.samples
    batch = next(iter(DataLoader(a, batch_size=4, collate_fn=collate_language_plans)))
    assert len(batch["instruction"]) == 4 and batch["source_levels"][0] == ("train",)


def test_held_out_colours_are_the_colours_the_tasks_test_variations_name():
    assert held_out_colours("pick_up_cup") == {"gray", "olive", "purple"}
    assert held_out_colours("push_button") == {"azure", "rose", "white"}
    assert {"magenta", "silver", "orange"} <= held_out_colours("stack_blocks")
    assert held_out_colours("open_door") == frozenset()


def _test_texts() -> tuple[set[str], set[tuple[str, ...]]]:
    variations = [v for level in TEST_LEVELS for v in level_variations(level) if is_implemented(v)]
    instructions = {i for v in variations for i in make_task(v).instructions()}
    plans = {tuple(step for sub in make_task(v).plan().to_json() for step in sub) for v in variations}
    return instructions, plans


def test_recolouring_renames_each_colour_one_way_everywhere_and_never_writes_a_test_variation():
    test_instructions, test_plans = _test_texts()
    rng = np.random.default_rng(0)
    recoloured = 0
    for s in LanguagePlanDataset(plan_paraphrases=1).samples:
        task, texts = s.variation.rsplit("+", 1)[0], [s.instruction, *(step for sub in s.plan for step in sub)]
        for _ in range(5):
            out = recolour(texts, task, rng)
            if not COLOUR_WORD.search(s.instruction):
                assert out == texts
                continue
            recoloured += 1
            # the same words round every colour, and one new colour for each old one, both ways
            assert [COLOUR_WORD.sub("C", t) for t in out] == [COLOUR_WORD.sub("C", t) for t in texts]
            pairs = {(a, b) for t, u in zip(texts, out) for a, b in zip(COLOUR_WORD.findall(t), COLOUR_WORD.findall(u))}
            assert len({a for a, _ in pairs}) == len({b for _, b in pairs}) == len(pairs)
            assert all(a != b for a, b in pairs if a in COLOUR_WORD.findall(s.instruction))
            assert not {c for t in out for c in COLOUR_WORD.findall(t)} & held_out_colours(task)
            assert out[0] not in test_instructions and tuple(out[1:]) not in test_plans
    assert recoloured > 500  # the colour tasks' samples, five draws each
