import dataclasses

import pytest
import torch

from clap_core.actor import Actor
from clap_core.actor.encoders import (PretrainedViewEncoder, ScratchViewEncoder, TextEncoder, byte_tokenizer,
                                      patch_means, tiny_clip_text, tiny_dinov2, tiny_siglip)
from clap_core.errors import UsageError
from clap_core.geometry import ViewGeometry


def views(batch=2, resolution=64, seed=0):
    g = torch.Generator().manual_seed(seed)
    return (torch.rand(batch, 3, 3, resolution, resolution, generator=g),
            torch.rand(batch, 3, resolution, resolution, generator=g),
            torch.rand(batch, 3, 3, resolution, resolution, generator=g) - 0.5 + 1.1,
            torch.rand(batch, 3, resolution, resolution, generator=g) > 0.2)


def test_pretrained_encoders_give_one_grid_from_different_patch_sizes():
    # SigLIP made for 224 px (interpolated to 64 px), DINOv2 (patch 14) at 56 px: both a 4x4 grid
    geometry = ViewGeometry(resolution=64)
    siglip, dinov2 = tiny_siglip(16, image_size=224), tiny_dinov2(image_size=224)
    encoder = PretrainedViewEncoder(siglip.vision_model, dinov2, grid=4, channels=8, geometry=geometry)
    assert (encoder.siglip_size, encoder.dinov2_size) == (64, 56)
    rgb, depth, xyz, mask = views()
    tokens = encoder(rgb, depth, xyz, mask)
    assert tokens.shape == (2, 3, 4, 4, 8)
    # the 3D position embedding sees the xyz: other points, other tokens
    assert not torch.allclose(tokens, encoder(rgb, depth, xyz + 0.1, mask))


def test_scratch_encoder_patchifies_the_ten_raw_channels():
    encoder = ScratchViewEncoder(grid=4, channels=8, geometry=ViewGeometry(resolution=64))
    assert encoder.patchify[0].in_channels == 10 and encoder.patchify[0].kernel_size == (16, 16)
    assert encoder(*views()).shape == (2, 3, 4, 4, 8)


def test_patch_means_average_only_filled_pixels():
    values = torch.arange(16.0).view(1, 1, 4, 4)
    mask = torch.zeros(1, 4, 4, dtype=torch.bool)
    mask[0, 0, 0] = mask[0, 1, 1] = True
    mean, filled = patch_means(values, mask, grid=2)
    assert mean[0, 0, 0, 0].item() == pytest.approx((0 + 5) / 2)
    assert filled[0, 0].tolist() == [[0.5, 0.0], [0.0, 0.0]]


def test_text_encoders_pad_to_a_fixed_length():
    tokenizer = byte_tokenizer(24)
    ids = tokenizer(["open the drawer"], padding="max_length", max_length=24)["input_ids"][0]
    assert tokenizer.decode(ids, skip_special_tokens=True) == "open the drawer"
    for model in (tiny_siglip(24, 64).text_model, tiny_clip_text(24)):
        tokens = TextEncoder(model, tokenizer, 24)(["open the drawer", "press the button"])
        assert tokens.shape == (2, 24, 64)


def test_encoders_load_by_path_from_save_pretrained(tmp_path, tiny):
    siglip, dinov2, clip = tiny_siglip(tiny.text_length, 64), tiny_dinov2(56), tiny_clip_text(tiny.text_length)
    tokenizer = byte_tokenizer(tiny.text_length)
    for name, model in (("siglip", siglip), ("dinov2", dinov2), ("clip", clip)):
        model.save_pretrained(tmp_path / name)
        tokenizer.save_pretrained(tmp_path / name)
    actor = Actor(dataclasses.replace(tiny, siglip=str(tmp_path / "siglip"), dinov2=str(tmp_path / "dinov2")))
    assert torch.equal(actor.fine.encoder.siglip.embeddings.patch_embedding.weight,
                       siglip.vision_model.embeddings.patch_embedding.weight)
    assert torch.equal(actor.text.model.embeddings.token_embedding.weight,
                       siglip.text_model.embeddings.token_embedding.weight)
    assert torch.equal(actor.fine.encoder.dinov2.embeddings.cls_token, dinov2.embeddings.cls_token)
    scratch = Actor(dataclasses.replace(tiny, encoders="scratch", clip=str(tmp_path / "clip")))
    loaded = scratch.text.model.state_dict()
    assert all(torch.equal(loaded[k], v) for k, v in clip.state_dict().items())


def test_a_missing_encoder_is_a_usage_error(tmp_path, tiny):
    with pytest.raises(UsageError, match="SiglipModel"):
        Actor(dataclasses.replace(tiny, siglip=str(tmp_path / "nothing-here")))
