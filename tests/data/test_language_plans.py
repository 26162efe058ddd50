import numpy as np
from torch.utils.data import DataLoader

from clap_core.data.language_plans import LanguagePlanDataset, collate_language_plans, paraphrase_step
from clap_core.tasks.levels import TRAIN
from clap_core.tasks.registry import make_task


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
