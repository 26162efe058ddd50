"""Fine-tuning on the tiny model saved as if it were a pretrained checkpoint: the paper's LoRA setting."""

import dataclasses

import pytest
import torch
from safetensors.torch import load_file

from clap_core.errors import UsageError
from clap_core.planner import PlannerConfig, build_job
from clap_core.planner.config import resolve_planner_config
from clap_core.planner.model import answer_only, build_tiny, load_pretrained, save_planner
from clap_core.planner.training import MODEL_INPUTS, POINTER_INPUTS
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
    where = "merger" if ".visual.merger." in name else "vision" if ".visual." in name else "language model"
    if "lora_" in name:
        return f"{where} lora_A" if "lora_A" in name else f"{where} lora_B"
    return where


@pytest.mark.parametrize("vision", ["lora", "full", "frozen"])
def test_a_lora_step_changes_only_the_adapters_and_the_vision_tower(data_dir, pretrained, vision):
    job = build_job(data_dir, _config(str(pretrained), vision=vision))
    model = job.build_model()
    before = {n: p.detach().clone() for n, p in model.named_parameters()}
    steps = job.train_dataset().sources["steps"][0]
    _one_step(job, model, [steps[0], steps[5]])
    changed: dict[str, set[bool]] = {}
    for name, p in model.named_parameters():
        changed.setdefault(_group(name), set()).add(not torch.equal(p, before[name]))
    # lora_A gets no gradient on the first step (lora_B starts at zero), so it may stay as it was
    assert changed["language model lora_B"] == {True}
    assert changed["language model"] == {False} and changed["merger"] == {False}
    assert changed["vision"] == ({True} if vision == "full" else {False})
    assert changed.get("vision lora_B") == ({True} if vision == "lora" else None)
    assert "merger lora_A" not in changed


def test_the_paper_preset_trains_exactly_lora_on_the_vision_tower_and_the_llm_linears(data_dir, pretrained):
    paper = resolve_planner_config("paper", model=str(pretrained))
    assert (paper.vision, paper.lora_rank, paper.lora_alpha) == ("lora", 8, 32)
    job = build_job(data_dir, dataclasses.replace(paper, image_size=IMAGE_SIZE, language_plans=False,
                                                  object_positions=False))
    model = job.build_model()
    trainable = {n: p for n, p in model.named_parameters() if p.requires_grad}
    assert trainable and all(".lora_A." in n or ".lora_B." in n for n in trainable)
    # every linear layer of the base model's vision blocks and language-model layers is adapted, nothing else
    base = {n: m for n, m in load_pretrained(str(pretrained)).named_modules() if isinstance(m, torch.nn.Linear)}
    linears = {n for n in base if ".visual.blocks." in f".{n}" or ".language_model.layers." in f".{n}"}
    assert any(".merger." in n for n in base) and any("lm_head" in n for n in base)  # linears that stay frozen
    adapted = {n.removeprefix("base_model.model.").rsplit(".lora_", 1)[0] for n in trainable}
    assert adapted == linears and any(".visual.blocks." in f".{n}" for n in adapted)
    assert sum(p.numel() for p in trainable.values()) == sum(8 * (base[n].in_features + base[n].out_features)
                                                             for n in linears)
    assert [id(p) for p in job.trainable_parameters(model)] == [id(p) for p in trainable.values()]


def test_save_and_load_give_identical_generations(data_dir, pretrained, tmp_path):
    job = build_job(data_dir, _config(str(pretrained)))
    model = job.build_model()
    steps = job.train_dataset().sources["steps"][0]
    _one_step(job, model, [steps[0], steps[5]])
    job.save_model(model, tmp_path / "model")
    assert (tmp_path / "model" / "adapter_config.json").is_file()
    adapters = load_file(tmp_path / "model" / "adapter_model.safetensors")
    assert any(".visual.blocks." in k for k in adapters) and not any(".merger." in k for k in adapters)
    assert not (tmp_path / "model" / "vision_tower.safetensors").exists()  # vision lora: only adapters are trained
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


def test_the_tiny_tokenizers_spaces_apart_give_a_word_one_token_wherever_it_stands(data_dir):
    def words(tokenizer, text):
        return [tokenizer.decode([i]) for i in tokenizer(text, add_special_tokens=False)["input_ids"]]

    apart, merged = (build_job(data_dir, _config("tiny", tokenizer_spaces=spaces)).encoder.tokenizer
                      for spaces in ("apart", "merged"))
    # an answer names an object after a quote, an instruction after a space
    assert "drawer" in words(apart, '{"drawer"') and "drawer" in words(apart, "open the drawer")
    assert "drawer" not in words(merged, '{"drawer"') and " drawer" in words(merged, "open the drawer")
    for tokenizer in (apart, merged):
        text = '{"plan":["lift the olive cup 12 cm"]}'
        assert tokenizer.decode(tokenizer(text)["input_ids"]) == text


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


@pytest.mark.parametrize("pointer_head", [False, True])
def test_the_answer_only_loss_equals_the_loss_over_the_whole_sequences_logits(data_dir, pointer_head):
    job = build_job(data_dir, _config("tiny", pointer_head=pointer_head))
    model = job.build_model()
    sources = job.train_dataset().sources
    batch = job.collate([sources["steps"][0][0], sources["trajectory_plans"][0][1], sources["steps"][0][5]])
    loss, _ = job.loss(model, batch)
    vlm = model.vlm if pointer_head else model
    inputs = {k: batch[k] for k in MODEL_INPUTS if k in batch}
    full = vlm(**inputs)
    assert full.logits.shape[:2] == batch["labels"].shape  # the reference: logits at every position
    answer_inputs, targets = answer_only(inputs)
    assert vlm(**answer_inputs).logits.shape == (int((batch["labels"] != -100).sum()), full.logits.shape[-1])
    text_loss = model(**inputs, **{k: batch[k] for k in POINTER_INPUTS})["text_loss"] if pointer_head else loss
    torch.testing.assert_close(text_loss, full.loss)
    assert len(targets) == int((batch["labels"] != -100).sum())
