"""Training through the shared loop: an overfit run that the inference session then replays, exact resume,
and the checks a job makes before anything is written."""

import dataclasses

import pytest
import torch
from safetensors.torch import load_file

from clap_core.data.trajectories import TrajectoryConfig, TrajectoryDataset
from clap_core.errors import UsageError
from clap_core.geometry import ViewGeometry, Views, project
from clap_core.planner import Planner, PlannerConfig, build_job, prompts, resolve_planner_config
from clap_core.planner.decoding import Answer
from clap_core.planner.training import Tally, score_answer
from clap_core.training import OptimConfig, read_metrics, train

from .conftest import IMAGE_SIZE

pytestmark = pytest.mark.xdist_group("test_training")  # one xdist worker builds the overfit run once


def _config(**changes) -> PlannerConfig:
    values = dict(image_size=IMAGE_SIZE, pointer_head=True, language_plans=False, object_positions=False, augment=False,
                  view_cache=False, followups=0, val_fraction=0.25, val_samples=2, max_new_tokens=200)
    return PlannerConfig(**(values | changes))


@pytest.fixture(scope="module")
def overfit_run(data_dir, tmp_path_factory):
    """The tiny planner trained on the keyframes of the three training episodes (plans and steps: 14 samples)."""
    # with the pointer's offsets (the CPU preset's): without them the worst keypoint of this replay was 4.1 px off
    # (seed 0, one thread; it had passed on two) and 12 px for seed 2 at 600 steps; with them 0.95 px for seed 0
    # (bench/results/planner_grounding/overfit_robustness.py)
    job = build_job(data_dir, _config(pointer_offsets=True))
    assert job.train_dataset().counts() == {"steps": 7, "trajectory_plans": 7}
    run = tmp_path_factory.mktemp("overfit")
    # 400 steps: the text is learnt by about 200
    optim = OptimConfig(lr=3e-3, batch_size=7, steps=400, epochs=None, log_every=10, seed=0)
    train(job, run, optim)
    return job, run


def test_overfit_planner_replays_its_training_episodes_step_by_step(overfit_run, data_dir):
    job, run = overfit_run
    # the text's own loss: the pointer's soft cross-entropy against a Gaussian has a floor near 2
    assert [r["text_loss"] for r in read_metrics(run) if "text_loss" in r][-1] < 0.05
    planner = Planner.from_pretrained(run, device="cpu")
    pixel = ViewGeometry(resolution=IMAGE_SIZE).pixel_size.max()
    trajectories = TrajectoryDataset(data_dir, TrajectoryConfig(followups=0, augment=None, centre_noise=0.0,
                                                                geometry=ViewGeometry(resolution=IMAGE_SIZE),
                                                                zoom_views=False), files=job.files["episodes"][0])
    for file, episode in trajectories.episodes.items():
        session = planner.session(episode.instruction)
        first = [i for i, ref in enumerate(trajectories.refs) if ref.file == file]
        for k, index in enumerate(first):
            sample = trajectories[index]
            views = Views(*(sample[f"views_{n}"] for n in ("rgb", "xyz", "depth", "mask")))
            out = session.step(views)
            assert out.error is None, out.raw
            assert out.planned == (k == 0) and out.plan == episode.plan[0]
            assert out.step == episode.keyframes[k].step
            assert (out.keypoint_pixels - sample["keypoint_pixels"]).abs().max() <= 3, (out.raw, sample["keypoint_pixels"])
            # each coordinate is a weighted mean of two views' estimates, each within 3 px
            assert torch.linalg.norm(out.keypoint - sample["keypoint"]) <= 3 * 3 ** 0.5 * pixel
        assert session.plan_done and session.step(views).planned  # the plan's last step done: round 1 again


def test_validation_metrics_are_logged(overfit_run):
    _, run = overfit_run
    final = read_metrics(run)[-1]
    assert {"val/step_exact_match", "val/plan_exact_match", "val/keypoint_px", "val/keypoint_cm",
            "val/keypoint_cm_views_mean", "val/baseline_keypoint_cm", "val/parsed"} <= set(final)


def test_validation_lifts_a_pointers_objects_by_its_spread_and_reports_the_plain_mean_beside():
    geometry = ViewGeometry(resolution=IMAGE_SIZE)
    truth = project(torch.tensor([0.3, 0.1, 0.76], dtype=torch.float64), geometry)[0]
    written = (truth + 0.5).floor()
    written[1, 0] = min(written[1, 0] + 10, IMAGE_SIZE - 1)  # the front view points at another target
    text = prompts.objects_answer({"blue target": written.long().tolist()})
    spread = torch.ones(3, 2)
    spread[1, 0] = 10.0  # and says it is unsure along that axis
    conv = prompts.Conversation("objects", prompts.objects_prompt(["blue target"]), text,
                                target={"objects": {"blue target": truth}})
    tally = Tally()
    score_answer(tally, conv, Answer(text, text, 0, spreads=(spread,)), PlannerConfig(image_size=IMAGE_SIZE), geometry, {})
    metrics = tally.summary()
    assert metrics["object_cm_median"] < 0.2 * metrics["object_cm_views_mean_median"]
    assert metrics["object_cm/blue target"] == metrics["object_cm"]


class Kill(Exception):
    pass


def test_resume_reproduces_the_uninterrupted_loss_curve(data_dir, tmp_path):
    config = _config(object_positions=True, language_plans=True, augment=True, view_cache=True, val_samples=1,
                     max_new_tokens=8)
    optim = OptimConfig(lr=1e-3, batch_size=4, steps=4, epochs=None, log_every=1, save_every=2, seed=0)
    train(build_job(data_dir, config), tmp_path / "whole", optim)

    def kill_at_3(event):
        if event["step"] == 3:
            raise Kill

    with pytest.raises(Kill):
        train(build_job(data_dir, config), tmp_path / "cut", optim, progress=kill_at_3)
    train(build_job(data_dir, config), tmp_path / "cut", optim, resume=True)

    def losses(run):
        return [(r["step"], r.get("loss")) for r in read_metrics(run)]

    assert losses(tmp_path / "cut") == losses(tmp_path / "whole")
    a, b = (load_file(run / "model" / "model.safetensors") for run in (tmp_path / "whole", tmp_path / "cut"))
    assert all(torch.equal(a[k], b[k]) for k in a)


def test_bad_inputs_are_usage_errors_before_anything_is_written(data_dir, tmp_path):
    with pytest.raises(UsageError, match="does not exist"):
        build_job(tmp_path / "missing", _config())
    (tmp_path / "empty").mkdir()
    with pytest.raises(UsageError):
        build_job(tmp_path / "empty", _config())
    with pytest.raises(UsageError, match="object scene of the levels l4"):
        build_job(data_dir, _config(object_positions=True, object_levels=("l4",)))
    with pytest.raises(UsageError, match="--no-language-plans"):
        resolve_planner_config("cpu", no_reason_plan=True)
    with pytest.raises(UsageError, match="needs pointer_head"):  # the library's scenes would train nothing
        _config(pointer_head=False, object_library_text_loss="none")
    with pytest.raises(UsageError, match="object_library_text_loss is one of all, names, none"):
        _config(object_library_text_loss="digits")
    with pytest.raises(UsageError, match="tokenizer_spaces is one of merged, apart"):
        _config(tokenizer_spaces="none")
    with pytest.raises(UsageError, match="tokenizer_spaces apart is for the tiny model only"):
        _config(model="Qwen/Qwen2.5-VL-3B-Instruct", pointer_head=False, tokenizer_spaces="apart")
    with pytest.raises(UsageError, match=r"plan_recolour is a share in \[0, 1\]"):
        _config(plan_recolour=1.5)
    with pytest.raises(UsageError, match="patch_size is 14 or 7"):
        _config(patch_size=10)
    with pytest.raises(UsageError, match="patch_size 7 is for the tiny model only"):
        _config(model="Qwen/Qwen2.5-VL-3B-Instruct", patch_size=7, pointer_head=False, object_library_text_loss="all")
    assert list(tmp_path.iterdir()) == [tmp_path / "empty"] and not any((tmp_path / "empty").iterdir())


def test_an_older_run_folders_boolean_library_text_loss_reads_as_all_or_none():
    assert [_config(object_library_text_loss=v).object_library_text_loss for v in (True, False)] == ["all", "none"]


def test_presets_and_flags_resolve():
    cpu = resolve_planner_config("cpu", steps=3, lr=0.5, no_last_step=True, no_reason_objects=True)
    assert cpu.model == "tiny" and cpu.optim.steps == 3 and cpu.optim.epochs is None and cpu.optim.lr == 0.5
    assert not cpu.last_step and not cpu.reason_objects and cpu.reason_plan
    paper = resolve_planner_config("paper", epochs=0.5)
    assert paper.model == "Qwen/Qwen2.5-VL-3B-Instruct" and (paper.lora_rank, paper.lora_alpha) == (8, 32)
    assert paper.optim.lr == 3e-4 and paper.optim.batch_size * paper.optim.grad_accum == 64
    assert paper.optim.epochs == 0.5 and paper.optim.steps is None
    one_round = resolve_planner_config("cpu", no_reason_plan=True, no_language_plans=True)
    assert dataclasses.asdict(one_round)["reason_plan"] is False


def test_recoloured_round_one_copies_a_new_colour_from_the_task_into_the_plan(data_dir):
    from clap_core.data.language_plans import COLOUR_WORD, held_out_colours

    plain = build_job(data_dir, _config(language_plans=True))
    recoloured = build_job(data_dir, _config(language_plans=True, plan_recolour=1.0))
    seen = set()
    for source in ("trajectory_plans", "language_plans"):
        before, after = plain.train_dataset().sources[source][0], recoloured.train_dataset().sources[source][0]
        for i in range(len(before)):
            a, b = before[i], after[i]
            variation = before.plans[i].variation if source == "language_plans" else before.episodes[before.items[i][0]].id
            held_out = held_out_colours(variation.split("+")[0])
            if not COLOUR_WORD.search(a.prompt):  # open_drawer and the colourless tasks stay as they were
                assert (a.prompt, a.answer) == (b.prompt, b.answer)
                continue
            task_colours = set(COLOUR_WORD.findall(b.prompt.split("\n")[0]))
            assert task_colours != set(COLOUR_WORD.findall(a.prompt.split("\n")[0]))
            assert set(COLOUR_WORD.findall(b.answer)) <= task_colours and not task_colours & held_out
            assert prompts.parse_plan(b.answer) == b.target["plan"]
            seen |= task_colours
    assert len(seen) > 5
    # redrawn each epoch, the same draws for the same seed; validation is never recoloured
    again = build_job(data_dir, _config(language_plans=True, plan_recolour=1.0)).train_dataset().sources
    plans = recoloured.train_dataset().sources["trajectory_plans"][0]
    epoch0 = [plans[i].prompt for i in range(len(plans))]
    assert epoch0 == [again["trajectory_plans"][0][i].prompt for i in range(len(plans))]
    plans.set_epoch(1)
    assert [plans[i].prompt for i in range(len(plans))] != epoch0
    val_a, val_b = plain.val_dataset(), recoloured.val_dataset()
    assert [c.prompt for c in val_a] == [c.prompt for c in val_b]
    colours = recoloured.grounding_vocabulary()["plan_colours"]
    assert not {"azure", "rose", "white"} & set(colours["push_button"]) and "olive" in colours["push_button"]
    assert "plan_colours" not in plain.grounding_vocabulary()


def test_the_object_library_joins_the_object_positions_and_the_recorded_vocabulary(data_dir, tmp_path):
    import shutil

    from clap_core.data.collect import CollectConfig, collect
    from clap_core.tasks.object_library import LIBRARY_ID

    data = tmp_path / "data"
    shutil.copytree(data_dir, data)
    list(collect(data, CollectConfig(library_scenes=2, seed=5000, image_size=64))[1])
    config = _config(object_positions=True, val_fraction=0.0)  # every scene trains
    with_library, without = build_job(data, config), build_job(data, dataclasses.replace(config, object_library=False))
    counts = with_library.train_dataset().counts()
    assert counts["object_library"] == 2 and "object_library" not in without.train_dataset().counts()
    assert counts["object_positions"] == without.train_dataset().counts()["object_positions"]
    vocabulary = with_library.grounding_vocabulary()
    assert LIBRARY_ID in vocabulary["variations"] and LIBRARY_ID not in without.grounding_vocabulary()["variations"]
    library_names = {n for s in with_library.train_dataset().sources["object_library"][0].scenes.scenes for n in s.objects}
    assert library_names and library_names <= set(vocabulary["objects"])
    # the run records the corpus's pairs and that no test level is in its data
    from clap_core.tasks.training_objects import training_pairs

    recorded = {(t, c) for t, colours in vocabulary["object_library_pairs"].items() for c in colours}
    assert recorded and recorded <= training_pairs()
    assert vocabulary["test_level_variations"] == [] and vocabulary["held_out_pairs_shown"] == {}
    # pointer only: the library's answers carry no label, yet their names still query the pointer, and a batch of
    # them alone has a finite loss that reaches the pointer head
    pointer_only = build_job(data, dataclasses.replace(config, pointer_head=True, object_library_text_loss="none",
                                                       object_library_weight=2.0))
    library = pointer_only.train_dataset().sources["object_library"][0]
    assert pointer_only.train_dataset().counts()["object_library"] == 4
    batch = pointer_only.collate([library[0], library[1]])
    assert (batch["labels"] == -100).all() and len(batch["pointer_tokens"]) > 0
    model = pointer_only.build_model()
    loss, parts = pointer_only.loss(model, batch)
    loss.backward()
    assert parts["text_loss"] == 0 and parts["pointer_loss"] > 0
    assert any(p.grad is not None and p.grad.abs().sum() > 0 for p in model.head.parameters())
    # names only: the language model learns to write the library's names, each one, and none of its digits
    names_only = build_job(data, dataclasses.replace(config, pointer_head=True, object_library_text_loss="names"))
    scene = names_only.train_dataset().sources["object_library"][0][0]
    labels = names_only.collate([scene])["labels"][0]
    written = names_only.encoder.tokenizer.decode(labels[labels != -100])
    assert written == "".join(scene.target["objects"]) and not any(c.isdigit() for c in written)
