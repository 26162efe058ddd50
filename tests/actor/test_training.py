import dataclasses

import pytest
import torch
from safetensors.torch import load_file

from clap_core.actor import Actor, RVT2
from clap_core.actor.config import ActorConfig
from clap_core.actor.training import ActorJob, build_job, resolve_actor_config
from clap_core.errors import UsageError
from clap_core.training import read_metrics, train

from .conftest import rvt2


class Kill(Exception):
    pass


def without_timing(rows):
    return [{k: v for k, v in r.items() if k != "samples_per_s"} for r in rows]


def test_training_validates_on_held_out_episodes_and_resume_reproduces_the_run(episodes, tiny, tmp_path):
    job = build_job(episodes, tiny)
    assert set(job.train_files).isdisjoint(job.val_files) and len(job.val_files) == 1
    whole = tmp_path / "whole"
    metrics = train(job, whole, tiny.optim)
    assert {"val/translation_cm", "val/rotation_deg", "val/gripper_accuracy", "val/collision_accuracy"} <= set(metrics)
    assert 0 <= metrics["val/gripper_accuracy"] <= 1 and metrics["val/translation_cm"] > 0
    actor = Actor.from_pretrained(whole)
    assert actor.describe()["data_dir"] == str(episodes)

    def kill_at_3(event):
        if event["step"] == 3:
            raise Kill

    cut = tmp_path / "cut"
    with pytest.raises(Kill):
        train(build_job(episodes, tiny), cut, tiny.optim, progress=kill_at_3)
    train(build_job(episodes, tiny), cut, tiny.optim, resume=True)
    assert without_timing(read_metrics(cut)) == without_timing(read_metrics(whole))
    a, b = load_file(whole / "model" / "model.safetensors"), load_file(cut / "model" / "model.safetensors")
    assert all(torch.equal(a[k], b[k]) for k in a)


def test_rvt2_trains_and_reports_the_coarse_keypoint_error(episodes, tiny, tmp_path):
    config = dataclasses.replace(rvt2(tiny), optim=dataclasses.replace(tiny.optim, steps=1))
    metrics = train(build_job(episodes, config, val_data_dir=episodes), tmp_path / "rvt2", config.optim)
    assert metrics["val/coarse_keypoint_cm"] > 0 and "val/rotation_deg" in metrics
    assert isinstance(RVT2.from_pretrained(tmp_path / "rvt2"), RVT2)


def test_view_cache_gives_the_same_samples(episodes, tiny, tmp_path):
    cached = dataclasses.replace(tiny, cache=str(tmp_path / "cache"), draws_per_sample=2)
    plain, from_cache = ActorJob(dataclasses.replace(tiny, draws_per_sample=2), episodes).train_dataset(), \
        ActorJob(cached, episodes).train_dataset()
    for _ in range(2):  # the first pass fills the cache, the second reads it
        a, b = plain[3], from_cache[3]
        assert all(torch.equal(a[k], b[k]) for k in a if isinstance(a[k], torch.Tensor))
    with pytest.raises(UsageError, match="draws_per_sample"):
        ActorJob(dataclasses.replace(tiny, cache=str(tmp_path / "cache")), episodes)


def test_rotation_jitter_stays_within_minus_2_plus_1_and_is_seeded(episodes, tiny):
    samples = ActorJob(tiny, episodes).train_dataset()
    offsets = []
    for epoch in range(4):
        samples.set_epoch(epoch)
        for i in range(len(samples)):
            s = samples[i]
            offsets += ((s["rotation_given"] - s["rotation_bins"][:2] + 36) % 72 - 36).tolist()
    assert set(offsets) == {-2, -1, 0, 1}
    samples.set_epoch(0)  # the same draw on any worker or in a resumed run: seeded by (seed, epoch, index)
    assert torch.equal(samples[0]["rotation_given"], ActorJob(tiny, episodes).train_dataset()[0]["rotation_given"])


def test_missing_or_empty_data_is_a_usage_error(tmp_path, tiny):
    with pytest.raises(UsageError, match="does not exist"):
        build_job(tmp_path / "nothing", tiny)
    (tmp_path / "empty").mkdir()
    with pytest.raises(UsageError):
        build_job(tmp_path / "empty", tiny)


def test_presets_and_flags_resolve(tmp_path):
    cpu = resolve_actor_config()
    assert cpu.encoders == "pretrained" and cpu.siglip == "tiny" and cpu.optim.optimizer == "lamb"
    assert cpu.optim.lr == pytest.approx(2.4e-3 * cpu.optim.batch_size / 192)
    paper = resolve_actor_config("paper")
    assert (paper.siglip, paper.dinov2, paper.optim.lr, paper.optim.batch_size, paper.optim.epochs) == \
        ("google/siglip-base-patch16-224", "facebook/dinov2-base", 2.4e-3, 192, 5)
    # a batch size without a learning rate scales the preset's lr linearly
    assert resolve_actor_config("paper", batch_size=48).optim.lr == pytest.approx(6e-4)
    assert resolve_actor_config("paper", batch_size=48, lr=1e-3).optim.lr == 1e-3
    baseline = resolve_actor_config(baseline="rvt2", steps=7)
    assert (baseline.baseline, baseline.encoders, baseline.optim.steps, baseline.optim.epochs) == ("rvt2", "scratch", 7, None)
    assert resolve_actor_config("paper", baseline="rvt2").patch_size == 14
    user = tmp_path / "mine.yaml"
    user.write_text("view_size: 96\noptim:\n  val_every: 3\n")
    mine = resolve_actor_config(config=user, encoders="scratch", val_every=5)
    assert (mine.view_size, mine.encoders, mine.optim.val_every) == (96, "scratch", 5)
    with pytest.raises(UsageError, match="encoders"):
        resolve_actor_config(encoders="imagenet")
    with pytest.raises(UsageError, match="preset"):
        resolve_actor_config("gpu")
    with pytest.raises(ValueError, match="multiple"):
        ActorConfig(view_size=100)


def test_reference_metrics_of_the_mean_action_and_the_given_centre(episodes, tiny):
    from clap_core.actor.training import reference_metrics

    metrics = reference_metrics(ActorJob(tiny, episodes))
    assert set(metrics) == {"mean_action/translation_cm", "mean_action/rotation_deg", "mean_action/gripper_accuracy",
                            "mean_action/collision_accuracy", "zoom_centre/translation_cm"}
    # the centre is the keypoint plus uniform noise of at most 5 cm per axis
    assert 0 < metrics["zoom_centre/translation_cm"] <= 5 * 3 ** 0.5
    assert metrics["mean_action/translation_cm"] > 1 and 0 <= metrics["mean_action/gripper_accuracy"] <= 1
