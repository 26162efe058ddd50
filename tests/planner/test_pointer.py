"""The pointer head: which patch is where, what it reads out, what it learns from, and that it saves and
loads with the planner."""

import pytest
import torch

from clap_core.planner.encoding import Encoder, view_images
from clap_core.planner.model import MERGED_PX, build_tiny, load_planner, save_planner, tiny_processor
from clap_core.planner.pointer import (SIGMA_PATCHES, GroundedPlanner, PointerHead, PointScores, patch_grids,
                                       point_values, query_token_indices, rewrite_points)

from .conftest import IMAGE_SIZE

PATCH = 14


@pytest.fixture(scope="module")
def processor_7px():
    return tiny_processor(IMAGE_SIZE, patch_size=7)


@pytest.mark.parametrize("patch", [14, 7])
def test_patch_grids_put_every_processor_patch_where_it_is_in_the_view(patch, processor, processor_7px):
    processor = processor if patch == 14 else processor_7px
    # channel 0 encodes the pixel's row, channel 1 its column: each patch's mean says where the patch is
    side = torch.arange(IMAGE_SIZE, dtype=torch.float32) / (IMAGE_SIZE - 1)
    rgb = torch.stack([side[:, None].expand(IMAGE_SIZE, IMAGE_SIZE), side[None].expand(IMAGE_SIZE, IMAGE_SIZE),
                       torch.zeros(IMAGE_SIZE, IMAGE_SIZE)])
    out = processor.image_processor(images=view_images(rgb[None]), return_tensors="pt")
    patches = out["pixel_values"].reshape(len(out["pixel_values"]), 3, -1).mean(-1)  # (patches, channel)
    grid = patch_grids(patches, out["image_grid_thw"], merge=MERGED_PX // patch)[0]
    rows, cols = grid[0], grid[1]
    assert grid.shape[-2:] == (IMAGE_SIZE // patch,) * 2
    assert torch.all(rows[1:] > rows[:-1]) and torch.allclose(rows, rows[:, :1].expand_as(rows))
    assert torch.all(cols[:, 1:] > cols[:, :-1]) and torch.allclose(cols, cols[:1].expand_as(cols))


def test_readout_is_the_peak_patch_centre_refined_by_its_neighbours():
    head = PointerHead(text_dim=8, vision_dim=8, patch_size=PATCH)
    h = w = 4
    logits = torch.full((1, 3, h * w), -30.0)
    logits[0, 0, 1 * w + 2] = 10.0  # view 0: row 1, column 2 alone
    logits[0, 1, 0] = logits[0, 1, 1] = 10.0  # view 1: two neighbours alike -> their midpoint
    logits[0, 2, 3 * w + 3] = 10.0
    logits[0, 2, 0] = 9.0  # a far second peak is ignored
    pixels = head.readout(PointScores(logits), h, w).pixels[0]
    centre = (PATCH - 1) / 2
    assert torch.allclose(pixels[0], torch.tensor([2 * PATCH + centre, PATCH + centre]))
    assert torch.allclose(pixels[1], torch.tensor([PATCH / 2 + centre, centre]))
    assert torch.allclose(pixels[2], torch.tensor([3 * PATCH + centre, 3 * PATCH + centre]))


def test_the_spread_says_how_sure_each_view_is_along_each_axis():
    head = PointerHead(text_dim=8, vision_dim=8, patch_size=PATCH)
    h = w = 4
    logits = torch.full((1, 3, h * w), -30.0)
    logits[0, 0, 1 * w + 2] = 10.0  # view 0: one patch
    logits[0, 1, 2 * w + 0] = logits[0, 1, 2 * w + 3] = 10.0  # view 1: two far patches on one row (u unsure)
    logits[0, 2, 0] = logits[0, 2, 3 * w] = 10.0  # view 2: two far patches in one column (v unsure)
    spread = head.readout(PointScores(logits), h, w).spread[0]
    floor = SIGMA_PATCHES * PATCH  # a single patch is as sure as the training target allows
    assert torch.allclose(spread[0], torch.tensor([floor, floor]))
    assert torch.allclose(spread[1], torch.tensor([1.5 * PATCH, floor]))  # half the distance between the peaks
    assert torch.allclose(spread[2], torch.tensor([floor, 1.5 * PATCH]))


def test_the_loss_is_lowest_when_the_scores_peak_at_the_target():
    head = PointerHead(text_dim=8, vision_dim=8, patch_size=PATCH)
    h = w = 4
    target = torch.tensor([[[2 * PATCH + 6.5, PATCH + 6.5]] * 3])  # (1, 3, 2): row 1, column 2
    right, wrong = torch.zeros(1, 3, h * w), torch.zeros(1, 3, h * w)
    right[..., 1 * w + 2] = 2.0  # about as peaked as the target itself
    wrong[..., 3 * w + 0] = 2.0
    flat = torch.zeros(1, 3, h * w)
    assert (head.loss(PointScores(right), target, h, w) < head.loss(PointScores(flat), target, h, w)
            < head.loss(PointScores(wrong), target, h, w))


def test_offsets_move_the_readout_off_the_patch_grid_and_are_trained_towards_the_target():
    torch.manual_seed(0)
    head = PointerHead(text_dim=8, vision_dim=8, patch_size=PATCH, offsets=True)
    h = w = 4
    logits = torch.full((1, 3, h * w), -30.0)
    logits[..., 1 * w + 2] = 10.0  # row 1, column 2 alone
    offsets = torch.zeros(1, 3, h * w, 2)
    offsets[..., 1 * w + 2, :] = torch.tensor([3.0, -2.0])
    centre = torch.tensor([2 * PATCH + (PATCH - 1) / 2, PATCH + (PATCH - 1) / 2])
    pixels = head.readout(PointScores(logits, offsets), h, w).pixels[0]
    assert torch.allclose(pixels, (centre + torch.tensor([3.0, -2.0])).expand(3, 2))
    # an offset past the view's edge reads out at the edge: a pixel every answer grammar accepts
    corner = torch.full((1, 3, h * w), -30.0)
    corner[0, 0, 0], corner[0, 1, h * w - 1], corner[0, 2, w - 1] = 10.0, 10.0, 10.0
    outward = torch.zeros(1, 3, h * w, 2)
    outward[0, 0, 0], outward[0, 1, -1], outward[0, 2, w - 1] = torch.tensor([-9.0, -9.0]), 9.0, torch.tensor([9.0, -9.0])
    edge = head.readout(PointScores(corner, outward), h, w).pixels[0]
    last = w * PATCH - 1
    assert torch.equal(edge, torch.tensor([[0.0, 0.0], [last, last], [last, 0.0]]))
    # a few steps on the loss alone bring the read-out point to a target between patch centres
    target = (centre + torch.tensor([4.0, 5.0])).expand(1, 3, 2)
    queries, grids = torch.randn(1, 8), torch.randn(3, 8, h, w)
    optim = torch.optim.Adam(head.parameters(), lr=0.05)
    first = torch.zeros(1, dtype=torch.long)

    @torch.no_grad()
    def error():
        return float((head.readout(head.score(queries, grids, first), h, w).pixels - target).norm(dim=-1).mean())

    before = error()
    # at a constant rate Adam circles the target 0.5-1.7 px off; a rate decaying to zero settles within 0.04 px
    # on any of 30 initialisations (it failed on another CPU at 200 constant steps: 1.16 against 1.0)
    steps = 300
    schedule = torch.optim.lr_scheduler.LambdaLR(optim, lambda step: 1 - step / steps)
    for _ in range(steps):
        optim.zero_grad()
        head.loss(head.score(queries, grids, first), target, h, w).backward()
        optim.step()
        schedule.step()
    assert error() < 0.5 < before


def test_point_values_are_found_rewritten_and_queried_before_their_first_digit(processor):
    answer = '{"objects":{"red cup":[[1,2],[3,4],[5,6]]},"step":"grasp it","keypoint":[[10,20],[30,40],[50,55]]}'
    values = point_values(answer)
    assert [answer[i] for i, _ in values] == ["1", "1"]
    assert values[1][1].tolist() == [[10, 20], [30, 40], [50, 55]]
    new = rewrite_points(answer, [torch.tensor([[0.4, 0.6]] * 3), torch.tensor([[7.5, 8.49]] * 3)])
    assert '"red cup":[[0,1],[0,1],[0,1]]' in new and '"keypoint":[[8,8],[8,8],[8,8]]' in new
    indices, pixels = query_token_indices(processor.tokenizer, answer)
    tokens = processor.tokenizer(answer, add_special_tokens=False)["input_ids"]
    written = [processor.tokenizer.decode(tokens[:i + 1]) for i in indices]
    assert [w.endswith("[[") for w in written] == [True, True]
    assert [answer[len(w)] for w in written] == ["1", "1"] and torch.equal(pixels[1], values[1][1])


def test_a_planner_with_a_pointer_saves_and_loads_bit_for_bit(processor, tmp_path):
    model = build_tiny(processor, seed=3, image_size=IMAGE_SIZE, pointer=True, pointer_offsets=True)
    torch.nn.init.normal_(model.head.query.weight)  # not the initial values a fresh head would have
    save_planner(model, processor, tmp_path)
    reloaded = load_planner(tmp_path, base=None)
    assert isinstance(reloaded, GroundedPlanner)
    a, b = model.state_dict(), reloaded.state_dict()
    assert a.keys() == b.keys() and all(torch.equal(a[k], b[k]) for k in a)
    pointer, inputs = _step_batch(Encoder(processor))
    assert all(map(torch.equal, model.point(*pointer, **inputs), reloaded.point(*pointer, **inputs)))


def _step_batch(encoder):
    """A step answer's pointer queries and model inputs, as training encodes them."""
    from clap_core.planner.prompts import Conversation

    conv = Conversation("step", "where?", '{"step":"grasp","keypoint":[[1,2],[3,4],[5,6]]}',
                        images=torch.rand(3, 3, IMAGE_SIZE, IMAGE_SIZE, generator=torch.Generator().manual_seed(0)))
    batch = encoder.training_batch([conv])
    keys = ("pointer_rows", "pointer_tokens", "pointer_images")
    inputs = {k: v for k, v in batch.items() if k not in keys + ("labels", "pointer_targets")}
    return [batch[k] for k in keys], inputs


def test_seven_px_patches_keep_the_language_models_tokens_and_double_the_pointers_grid(processor, processor_7px,
                                                                                         tmp_path):
    (_, inputs_14), (pointer_7, inputs_7) = (_step_batch(Encoder(p)) for p in (processor, processor_7px))
    assert torch.equal(inputs_7["input_ids"], inputs_14["input_ids"])  # as many image tokens a view
    model = build_tiny(processor_7px, seed=1, image_size=IMAGE_SIZE, pointer=True, pointer_offsets=True)
    scores, _, grid = model.point_scores(*pointer_7, **inputs_7)
    assert grid == (IMAGE_SIZE // 7,) * 2 and scores.logits.shape == (1, 3, (IMAGE_SIZE // 7) ** 2)
    save_planner(model, processor_7px, tmp_path)
    reloaded = load_planner(tmp_path, base=None)
    assert reloaded.vlm.model.visual.config.patch_size == 7
    assert all(map(torch.equal, model.point(*pointer_7, **inputs_7), reloaded.point(*pointer_7, **inputs_7)))
