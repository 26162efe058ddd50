"""Fine-tuning on the tiny model saved as if it were a pretrained checkpoint: the paper's LoRA setting."""

import pytest
import torch

from clap_core.errors import UsageError
from clap_core.planner import PlannerConfig, build_job
from clap_core.planner.model import build_tiny, save_planner
from clap_core.planner.decoding import DECODINGS, Decoder

from .conftest import IMAGE_SIZE


@pytest.fixture(scope="module")
def pretrained(processor, tmp_path_factory):
    """A tiny model written in the save_pretrained layout, standing in for Qwen/Qwen2.5-VL-3B-Instruct."""
    folder = tmp_path_factory.mktemp("pretrained")
    save_planner(build_tiny(processor, seed=1), processor, folder)
    return folder


def _config(model: str, **changes) -> PlannerConfig:
    return PlannerConfig(model=model, image_size=IMAGE_SIZE, language_plans=False, object_positions=False,
                         augment=False, view_cache=False, **changes)


def _one_step(job, model, samples):
    batch = job.collate(samples)
    optimizer = torch.optim.AdamW(job.trainable_parameters(model), lr=1e-2)
    loss, _ = job.loss(model, batch)
    loss.backward()
    optimizer.step()


def _group(name: str) -> str:
    if "lora_" in name:
        return "lora_A" if "lora_A" in name else "lora_B"
    if ".visual.merger." in name:
        return "merger"
    return "vision" if ".visual." in name else "language model"


@pytest.mark.parametrize("train_vision", [True, False])
def test_a_lora_step_changes_only_the_adapters_and_the_vision_tower(data_dir, pretrained, train_vision):
    job = build_job(data_dir, _config(str(pretrained), train_vision=train_vision))
    model = job.build_model()
    before = {n: p.detach().clone() for n, p in model.named_parameters()}
    steps = job.train_dataset().sources["steps"][0]
    _one_step(job, model, [steps[0], steps[5]])
    changed: dict[str, set[bool]] = {}
    for name, p in model.named_parameters():
        changed.setdefault(_group(name), set()).add(not torch.equal(p, before[name]))
    # lora_A gets no gradient on the first step (lora_B starts at zero), so it may stay as it was
    assert changed["lora_B"] == {True}
    assert changed["language model"] == {False} and changed["merger"] == {False}
    assert changed["vision"] == ({True} if train_vision else {False})


def test_save_and_load_give_identical_generations(data_dir, pretrained, tmp_path):
    job = build_job(data_dir, _config(str(pretrained)))
    model = job.build_model()
    steps = job.train_dataset().sources["steps"][0]
    _one_step(job, model, [steps[0], steps[5]])
    job.save_model(model, tmp_path / "model")
    assert (tmp_path / "model" / "adapter_config.json").is_file() and (tmp_path / "model" / "adapter_model.safetensors").is_file()
    reloaded = job.load_model(tmp_path / "model")
    model.eval(), reloaded.eval()
    for decoding in DECODINGS:
        before, after = (Decoder(m, job.encoder, IMAGE_SIZE, job.config.prompt_options, decoding, max_new_tokens=40)
                         for m in (model, reloaded))
        for conv in (steps[0], steps[7]):
            assert before.answer(conv).text == after.answer(conv).text
    trained = {n: p for n, p in model.named_parameters() if p.requires_grad}
    assert trained.keys() == {n for n, p in reloaded.named_parameters() if p.requires_grad}
    assert all(torch.equal(p, dict(reloaded.named_parameters())[n]) for n, p in trained.items())


def test_the_tiny_model_trains_every_weight(data_dir):
    job = build_job(data_dir, _config("tiny"))
    model = job.build_model()
    assert len(job.trainable_parameters(model)) == len(list(model.parameters()))


def test_an_unknown_model_is_a_usage_error(data_dir, tmp_path):
    with pytest.raises(UsageError, match="cannot load the planner"):
        build_job(data_dir, _config(str(tmp_path / "no-such-model")))


def test_gradient_checkpointing_gives_the_same_gradients(data_dir):
    grads = []
    for checkpointing in (False, True):
        job = build_job(data_dir, _config("tiny", gradient_checkpointing=checkpointing))
        model = job.build_model()
        model.train()
        steps = job.train_dataset().sources["steps"][0]
        loss, _ = job.loss(model, job.collate([steps[0], steps[5]]))
        loss.backward()
        grads.append(torch.cat([p.grad.flatten() for p in model.parameters()]))
    torch.testing.assert_close(grads[0], grads[1])
