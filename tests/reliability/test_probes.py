"""The adversarial new-user probes of issue 16, each kept as a test (probes that need trained runs live beside
the end-to-end tests in tests/cli/test_train_and_evaluate.py, the training-state ones in tests/training):

  folder from someone else   a dataset index row naming a file outside the dataset, or none
  torn writes                a torn last line of results.jsonl / episodes.jsonl before the next append
  dead workers               kill -9 of a pool worker; SIGINT (Ctrl-C) reaching the workers
  concurrent writers         two collects on one folder
  typed configs              3e-4, 10.5 and true steps, 2.5 batch size, .inf epochs, .nan interval
  one error line             a write that fails mid-run (a full disk: a config, a video, an export, weights), a
                             corrupt results config.json, --ray bogus
  matching summary           a results folder resumed with other --tasks
  rich markup                "[/]" in the task text and in the video path, brackets in an export's path
  links inside a folder      a linked .clap.lock, results.jsonl, episodes/, videos/ or .model.old (issue 29)
  another command's folder   a training run's --out over an evaluation, an evaluation over a dataset
  forged files               npz members whose header claims 10^13 elements, a wrong shape or dtype, indices out
                             of range, null header fields; checkpoint configs with text, lists or absurd sizes;
                             checkpoint weights missing, extra, NaN or infinite
"""

from __future__ import annotations

import io
import json
import os
import resource
import shutil
import signal
import threading
import time
import zipfile
from pathlib import Path

import imageio.v2 as imageio
import numpy as np
import pytest
from typer.testing import CliRunner

from clap_cli.main import app
from clap_core.data.collect import CollectConfig, collect
from clap_core.data.dataset import Dataset
from clap_core.errors import ClapError, CorruptDataError
from clap_core.files import append_jsonl, read_jsonl
from clap_core.folder_lock import LOCK_FILE
from clap_core.parallel import run_jobs

pytestmark = pytest.mark.xdist_group("test_probes")  # one xdist worker builds the probed dataset once

runner = CliRunner()
COLLECT = ["--tasks", "push_button+4", "--episodes-per-variation", "2", "--image-size", "32",
           "--followup-observations", "1"]
EVALUATE = ["evaluate", "--tasks", "push_button+0,push_button+3", "--seeds", "200", "--episodes", "1",
            "--max-steps", "3"]


def invoke(*args, code=0):
    result = runner.invoke(app, [str(a) for a in args])
    assert result.exit_code == code, result.output
    return result


def one_error_line(result, *pieces):
    lines = result.stderr.splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: "), result.stderr
    assert "Traceback" not in result.output
    for piece in pieces:
        assert piece in lines[0], lines[0]
    return lines[0]


@pytest.fixture(scope="module")
def dataset(tmp_path_factory) -> Path:
    root = tmp_path_factory.mktemp("probe-data") / "ds"
    invoke("collect", root, *COLLECT)
    return root


def copy_dataset(source: Path, target: Path) -> Path:
    shutil.copytree(source, target)
    (target / LOCK_FILE).unlink(missing_ok=True)
    return target


# --- a folder from someone else: its index never reaches out of it

@pytest.mark.parametrize("name", ["../victim.npz", "{victim}", "escape/victim.npz"])
def test_an_index_row_naming_a_file_outside_the_dataset_is_refused_and_nothing_outside_is_touched(
        tmp_path, dataset, name):
    root = copy_dataset(dataset, tmp_path / "ds")
    victim = tmp_path / "victim.npz"
    victim.write_bytes(b"someone else's file")  # no archive: collect would take it for a damaged record
    linked = name.startswith("escape/")
    if linked:
        (root / "escape").symlink_to(tmp_path)
    append_jsonl(root / "episodes.jsonl", {"id": "push_button+4", "seed": 7, "task": "push_button", "variation": 4,
                                           "file": name.format(victim=victim)})
    result = invoke("collect", root, *COLLECT, code=2 if linked else 1)  # the writer refuses any link inside
    one_error_line(result, *(["holds a link", "escape"] if linked else ["not a file inside the dataset", "refused"]))
    assert victim.read_bytes() == b"someone else's file"
    with pytest.raises(CorruptDataError, match="not a file inside"):
        list(Dataset(root).episodes())


def test_an_index_row_without_a_file_is_one_error_line(tmp_path, dataset):
    root = copy_dataset(dataset, tmp_path / "ds")
    append_jsonl(root / "episodes.jsonl", {"id": "push_button+4", "seed": 9})
    one_error_line(invoke("collect", root, *COLLECT, code=1), 'row 3 has no "file"')


# --- torn writes: cut off before the next append, reported once, the record made again

def test_an_append_after_a_torn_last_line_starts_a_new_line(tmp_path):
    path = tmp_path / "rows.jsonl"
    append_jsonl(path, {"n": 1})
    with open(path, "a") as f:
        f.write('{"n": 2, "par')  # the process was killed mid-append
    assert read_jsonl(path) == [{"n": 1}]
    append_jsonl(path, {"n": 3})
    assert read_jsonl(path) == [{"n": 1}, {"n": 3}]
    append_jsonl(path, {"n": 4})  # before the fix: "line 2 is not valid JSON" from here on
    assert read_jsonl(path) == [{"n": 1}, {"n": 3}, {"n": 4}]


def test_a_torn_results_line_then_two_evaluations_give_the_uninterrupted_summary(tmp_path):
    whole, torn = tmp_path / "whole", tmp_path / "torn"
    invoke(*EVALUATE, "--out", whole)
    invoke(*EVALUATE, "--out", torn)
    results = torn / "results.jsonl"
    results.write_bytes(results.read_bytes()[:-40])  # the last line torn mid-write
    first = invoke(*EVALUATE, "--out", torn)
    assert first.stdout.count("torn last line") == 1
    second = invoke(*EVALUATE, "--out", torn)
    assert "torn last line" not in second.stdout
    assert json.loads((torn / "summary.json").read_text()) == json.loads((whole / "summary.json").read_text())
    assert len(read_jsonl(results)) == 2


def test_a_torn_index_line_is_cut_reported_and_its_episode_recorded_again(tmp_path, dataset):
    root = copy_dataset(dataset, tmp_path / "ds")
    index = root / "episodes.jsonl"
    index.write_bytes(index.read_bytes()[:-30])
    result = invoke("collect", root, *COLLECT)
    assert result.stdout.count("torn last line") == 1 and "1 new episodes kept" in result.stdout
    assert sorted(r["seed"] for r in Dataset(root).index()) == [0, 1]


# --- dead workers: detected, their jobs run again once, never a hang

def worker_pids() -> list[int]:
    """This process's pool workers (spawned: `from multiprocessing.spawn import spawn_main` on their command line)."""
    pids = []
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            ppid = int(stat.read_text().rsplit(")", 1)[1].split()[1])
            if ppid == os.getpid() and b"spawn_main" in (stat.parent / "cmdline").read_bytes():
                pids.append(int(stat.parent.name))
        except (OSError, ValueError, IndexError):
            continue
    return pids


def killer(kills: int, sig=signal.SIGKILL, after_s: float = 1.5) -> tuple[threading.Thread, list[int]]:
    """Kill one live pool worker `kills` times, each one `after_s` after it appeared (busy with a job by then)."""
    killed: list[int] = []

    def run():
        seen: dict[int, float] = {}
        deadline = time.monotonic() + 40
        while len(killed) < kills and time.monotonic() < deadline:
            now = time.monotonic()
            for pid in worker_pids():
                seen.setdefault(pid, now)
                if pid not in killed and now - seen[pid] > after_s:
                    os.kill(pid, sig)
                    killed.append(pid)
                    break
            time.sleep(0.05)

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    return thread, killed


def test_a_killed_worker_is_detected_and_its_job_run_again():
    thread, killed = killer(1)
    start = time.monotonic()
    results = list(run_jobs(time.sleep, [3.0, 3.0, 0.1, 0.1], workers=2))  # before: Pool.imap never returned
    thread.join()
    assert len(killed) == 1 and len(results) == 4 and time.monotonic() - start < 120  # about 7 s on an idle machine


def test_a_job_whose_worker_dies_twice_ends_with_an_error_naming_it():
    thread, killed = killer(2)
    with pytest.raises(ClapError, match=r"died .*twice while running .*5\.0"):
        list(run_jobs(time.sleep, [5.0], workers=2, describe=repr))
    thread.join()
    assert len(killed) == 2


def test_workers_ignore_ctrl_c_so_only_the_main_process_reports_it(capfd):
    thread, killed = killer(1, signal.SIGINT, after_s=0.0)  # a terminal's Ctrl-C reaches every worker, even one starting
    assert len(list(run_jobs(time.sleep, [2.0, 2.0], workers=2))) == 2
    thread.join()
    assert len(killed) == 1 and "KeyboardInterrupt" not in capfd.readouterr().err


# --- one writer per folder

def test_a_second_collect_on_a_folder_in_use_exits_2_naming_the_lock_and_the_process(tmp_path):
    root = tmp_path / "ds"
    total, outcomes = collect(root, CollectConfig(tasks=("push_button+4",), episodes_per_variation=1, image_size=32,
                                                  followup_observations=1))
    second = invoke("collect", root, *COLLECT, code=2)
    one_error_line(second, f"dataset folder {root} is locked by process {os.getpid()}")
    assert [o.success for o in outcomes] == [True] and len(Dataset(root)) == 1  # the first one works
    assert "1 new episodes kept" in invoke("collect", root, *COLLECT).stdout  # and once it is done, the next


# --- typed configs: refused before anything is written, naming the field and the file

@pytest.mark.parametrize("command, text, field", [
    (["train-actor", "{data}"], "optim: {steps: 10.5, epochs: null}", "optim.steps"),
    (["train-actor", "{data}"], "optim: {steps: true, epochs: null}", "optim.steps"),
    (["train-actor", "{data}"], "optim: {batch_size: 2.5}", "optim.batch_size"),
    (["finetune-planner", "{data}"], "optim: {epochs: .inf}", "optim.epochs"),
    (["collect", "{tmp}/ds", "--tasks", "push_button+4"], "followup_interval_s: .nan", "followup_interval_s"),
    (["evaluate", "--tasks", "push_button+0", "--out", "{tmp}/eval"], "episodes: 2.5", "episodes"),
])
def test_a_config_value_of_the_wrong_type_is_refused_naming_field_and_file(tmp_path, two_task_dataset, command, text,
                                                                          field):
    config = tmp_path / "config.yaml"
    config.write_text(text + "\n")
    result = invoke(*[c.format(tmp=tmp_path, data=two_task_dataset) for c in command], "--config", config, code=2)
    one_error_line(result, f"config field {field} in {config} must be")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["config.yaml"]


def test_a_float_in_exponent_notation_is_a_float(tmp_path):
    from clap_core.actor.training import resolve_actor_config

    config = tmp_path / "config.yaml"
    config.write_text("optim: {lr: 3e-4, steps: 10, epochs: null}\n")  # YAML 1.1 reads 3e-4 as a string
    assert resolve_actor_config("cpu", config).optim.lr == pytest.approx(3e-4)


# --- one error line: a full disk, a corrupt results config

def test_a_file_that_cannot_be_written_mid_run_is_one_error_line(tmp_path):
    out = tmp_path / "eval"
    limit = resource.getrlimit(resource.RLIMIT_FSIZE)
    resource.setrlimit(resource.RLIMIT_FSIZE, (300, limit[1]))  # files stop growing at 300 bytes, as on a full disk
    try:
        result = runner.invoke(app, [str(a) for a in (*EVALUATE, "--out", out)])
    finally:
        resource.setrlimit(resource.RLIMIT_FSIZE, limit)
    assert result.exit_code == 1, result.output
    one_error_line(result, f"could not write {out / 'config.json'}: File too large")
    assert not (out / "config.json").exists()


def test_a_video_that_cannot_be_written_whole_leaves_nothing_under_its_name(tmp_path):
    out = tmp_path / "eval"
    limit = resource.getrlimit(resource.RLIMIT_FSIZE)
    resource.setrlimit(resource.RLIMIT_FSIZE, (4096, limit[1]))  # the config fits, a video (26 kB) does not
    try:
        result = runner.invoke(app, [str(a) for a in (*EVALUATE, "--videos", "1", "--out", out)])
    finally:
        resource.setrlimit(resource.RLIMIT_FSIZE, limit)
    video = out / "videos" / "push_button+0" / "seed200_episode00.mp4"
    assert result.exit_code == 1, result.output
    one_error_line(result, f"could not write {video}: ffmpeg")  # before: a truncated mp4 under its name, exit 0
    assert list(video.parent.iterdir()) == []


def test_an_export_onto_a_full_disk_is_one_error_line_and_leaves_nothing(tmp_path, dataset):
    out = tmp_path / "out"
    limit = resource.getrlimit(resource.RLIMIT_FSIZE)
    resource.setrlimit(resource.RLIMIT_FSIZE, (4096, limit[1]))  # the frames' parquet and the videos do not fit
    try:
        result = runner.invoke(app, ["export", str(dataset), str(out)])
    finally:
        resource.setrlimit(resource.RLIMIT_FSIZE, limit)
    assert result.exit_code == 1, result.output
    one_error_line(result, f"could not write {out}: ")  # before: pyarrow's traceback
    assert list(tmp_path.iterdir()) == []


def test_weights_that_cannot_be_written_are_one_error_line_and_the_checkpoint_stays(tmp_path, untrained_runs):
    from clap_core.actor import Actor
    from clap_core.training.run_dir import save_checkpoint

    model, run = Actor.from_pretrained(untrained_runs / "actor"), tmp_path / "run"
    run.mkdir()
    save_checkpoint(run, model.save_pretrained, lambda path: path.write_bytes(b"state"))
    weights = (run / "model" / "model.safetensors").read_bytes()
    limit = resource.getrlimit(resource.RLIMIT_FSIZE)
    resource.setrlimit(resource.RLIMIT_FSIZE, (65536, limit[1]))  # the configs fit, the weights (3.5 MB) do not
    try:  # before: safetensors' own error, a traceback
        with pytest.raises(ClapError, match=f"could not write {run / 'model'}: .*File too large"):
            save_checkpoint(run, model.save_pretrained, lambda path: path.write_bytes(b"state"))
    finally:
        resource.setrlimit(resource.RLIMIT_FSIZE, limit)
    assert (run / "model" / "model.safetensors").read_bytes() == weights


def test_a_results_file_that_is_no_file_is_refused(tmp_path):
    out = tmp_path / "eval"
    out.mkdir()
    (out / "results.jsonl").symlink_to("/dev/zero")  # read as it was, it would never end
    one_error_line(invoke(*EVALUATE, "--out", out, code=2), "holds a link", "results.jsonl")  # refused at the lock
    (out / "results.jsonl").unlink()
    (out / "results.jsonl").mkdir()  # no file at all
    one_error_line(invoke(*EVALUATE, "--out", out, code=1), "results.jsonl is not a regular file")


def test_a_corrupt_results_config_is_one_error_line(tmp_path):
    out = tmp_path / "eval"
    out.mkdir()
    (out / "config.json").write_text('{"policy": "exp')
    one_error_line(invoke(*EVALUATE, "--out", out, code=1), "config.json is not a valid evaluation config")


# --- the summary matches the command

def test_a_results_folder_resumed_with_other_tasks_summarises_the_command_only(tmp_path):
    out = tmp_path / "eval"
    invoke(*EVALUATE, "--out", out)
    narrow = [a if a != "push_button+0,push_button+3" else "push_button+3" for a in EVALUATE]
    result = invoke(*narrow, "--out", out)
    summary = json.loads((out / "summary.json").read_text())
    assert list(summary["variations"]) == ["push_button+3"] and summary["episodes"] == 1
    assert "push_button+0" not in result.stdout and len(read_jsonl(out / "results.jsonl")) == 2


# --- rich markup in what a person types: text, not markup, and the work is kept

def test_markup_in_the_task_text_and_the_video_path_is_printed_and_the_video_written(tmp_path):
    video = tmp_path / "a[b]" / "x[red].mp4"
    # without a colour the text fits every push_button variation: one error line that prints the text as typed
    ambiguous = invoke("rollout", "--task", "push the [/] button", "--render", video, code=2)
    assert "push the [/] button" in ambiguous.output and not video.exists()
    result = invoke("rollout", "--task", "push the [/] maroon button", "--max-steps", "1", "--render", video,
                    "--video-size", "32", "--fps", "5")
    assert video.stat().st_size > 0 and len(imageio.mimread(video)) > 1
    assert str(video) in result.stdout.replace("\n", "")


# --- links inside a folder: refused before any work, the link's target unchanged

@pytest.mark.parametrize("link", [LOCK_FILE, "results.jsonl", "videos"])
def test_a_link_inside_a_results_folder_exits_2_and_leaves_its_target_alone(tmp_path, link):
    out, target = tmp_path / "eval", tmp_path / "target"
    out.mkdir()
    if link == "videos":
        target.mkdir()
    else:
        target.write_text("precious\n")
    (out / link).symlink_to(target)
    result = invoke(*EVALUATE, "--videos", "1", "--out", out, code=2)
    one_error_line(result, "holds a link", link)
    assert (list(target.iterdir()) == [] if link == "videos" else target.read_text() == "precious\n")


def test_a_linked_episodes_folder_in_a_dataset_exits_2_and_nothing_is_written_through_it(tmp_path, dataset):
    root = copy_dataset(dataset, tmp_path / "ds")
    elsewhere = tmp_path / "elsewhere"
    shutil.move(root / "episodes", elsewhere)
    (root / "episodes").symlink_to(elsewhere)
    before = sorted(p.name for p in elsewhere.rglob("*"))
    one_error_line(invoke("collect", root, *COLLECT, "--episodes-per-variation", "3", code=2), "holds a link")
    assert sorted(p.name for p in elsewhere.rglob("*")) == before


# --- another command's folder: refused before it is written

def test_an_evaluation_over_a_dataset_folder_is_refused_and_the_dataset_unchanged(tmp_path, dataset):
    root = copy_dataset(dataset, tmp_path / "ds")
    before = {p: p.read_bytes() for p in root.rglob("*") if p.is_file()}
    one_error_line(invoke(*EVALUATE, "--out", root, code=2), "holds a dataset folder")
    assert {p: p.read_bytes() for p in root.rglob("*") if p.is_file()} == before


def test_a_training_run_over_an_evaluation_folder_is_refused_and_its_config_kept(tmp_path, dataset):
    out = tmp_path / "eval"
    invoke(*EVALUATE, "--out", out)
    config = (out / "config.json").read_bytes()
    result = invoke("train-actor", dataset, "--out", out, "--steps", "1", code=2)
    one_error_line(result, "holds a results folder")
    assert (out / "config.json").read_bytes() == config


# --- a model folder with custom code: refused at once, its code never runs, nothing asked

@pytest.mark.parametrize("where", ["processor", "actor"])
def test_a_model_folder_that_asks_to_run_its_code_is_refused_and_the_code_never_runs(tmp_path, untrained_runs, where):
    run = shutil.copytree(untrained_runs / ("planner" if where == "processor" else "actor"), tmp_path / "run")
    marker = tmp_path / "code-ran"
    folder = run / "model"
    if where == "actor":
        folder = next(p.parent for p in folder.rglob("config.json") if p.parent != folder)  # an encoder's folder
    (folder / "custom.py").write_text(f"open({str(marker)!r}, 'w').write('ran')\n")
    config = next(p for p in folder.glob("*config.json"))
    content = json.loads(config.read_text())
    (folder / config.name).write_text(json.dumps(content | {"auto_map": {"AutoProcessor": "custom.Custom"}}))
    options = ["--planner", run, "--actor", "oracle"] if where == "processor" else ["--planner", "oracle", "--actor", run]
    started = time.perf_counter()
    result = invoke(*EVALUATE, "--policy", "clap", *options, "--out", tmp_path / "eval", code=2)
    assert time.perf_counter() - started < 5
    one_error_line(result, "runs no code from a model folder")
    assert not marker.exists()


# --- SIGTERM: the command stops as Ctrl-C stops it, its workers with it

def test_kill_of_an_evaluation_with_workers_exits_143_and_leaves_no_process(tmp_path):
    import subprocess
    import sys

    out = tmp_path / "eval"
    command = [sys.executable, "-m", "clap_cli.main", *map(str, EVALUATE), "--episodes", "6", "--workers", "2",
               "--out", str(out)]
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)

    def children() -> set[int]:
        found = subprocess.run(["pgrep", "-P", str(process.pid)], capture_output=True, text=True).stdout.split()
        return {int(pid) for pid in found}

    deadline = time.monotonic() + 120
    while len(children()) < 2 and time.monotonic() < deadline:  # the pool's workers (and the resource tracker)
        time.sleep(0.2)
    workers = children()
    assert len(workers) >= 2
    time.sleep(2)  # the workers are running episodes
    process.terminate()
    assert process.wait(timeout=10) == 143
    assert "terminated" in process.stderr.read()
    time.sleep(1)
    alive = {pid for pid in workers if Path(f"/proc/{pid}").exists()
             and Path(f"/proc/{pid}/stat").read_text().split()[2] != "Z"}
    assert not alive


# --- read files are validated before use

@pytest.mark.parametrize("change, message", [({"image_size": 100000}, "image_size must be a whole number"),
                                             ({"image_size": "128"}, "image_size must be a whole number"),
                                             ({"cameras": ["front", "../x"]}, "cameras must be among")])
def test_a_dataset_meta_with_an_impossible_camera_is_one_error_line_not_a_crash(tmp_path, dataset, change, message):
    root = copy_dataset(dataset, tmp_path / "ds")
    meta = json.loads((root / "meta.json").read_text())
    meta["configs"]["episodes"] |= change
    (root / "meta.json").write_text(json.dumps(meta))
    one_error_line(invoke("collect", root, *COLLECT, "--episodes-per-variation", "3", code=1), message)


@pytest.mark.parametrize("forged, message", [({"rate": 5.0}, "is no result"), ({"successes": 7}, "is no result"),
                                             ({"episodes": None}, "has no episodes")])
def test_a_forged_results_line_is_one_error_line_before_any_episode_runs(tmp_path, forged, message):
    out = tmp_path / "eval"
    invoke(*EVALUATE, "--out", out)
    rows = read_jsonl(out / "results.jsonl")
    rows[0] = {k: v for k, v in (rows[0] | forged).items() if v is not None}
    (out / "results.jsonl").write_text("".join(json.dumps(r) + "\n" for r in rows))
    one_error_line(invoke(*EVALUATE, "--seeds", "200,300", "--out", out, code=1), message, "results.jsonl row 1")
    assert len(read_jsonl(out / "results.jsonl")) == 2  # nothing ran, nothing appended


def npy(array: np.ndarray, shape: tuple | None = None) -> bytes:
    """An archive member's bytes: `array` as .npy, its header claiming `shape` when given (a forged header)."""
    buffer = io.BytesIO()
    if shape is None:
        np.save(buffer, array)
    else:
        np.lib.format.write_array_header_1_0(buffer, {"descr": np.lib.format.dtype_to_descr(array.dtype),
                                                      "fortran_order": False, "shape": shape})
        buffer.write(array.tobytes())
    return buffer.getvalue()


def forge_member(path: Path, name: str, forge) -> None:
    """Rewrite member `name` of the npz at `path` with forge(its array) -> .npy bytes."""
    with zipfile.ZipFile(path) as archive:
        members = {n: archive.read(n) for n in archive.namelist()}
        with archive.open(f"{name}.npy") as f:
            original = np.lib.format.read_array(f)
    members[f"{name}.npy"] = forge(original)
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as archive:
        for member, data in members.items():
            archive.writestr(member, data)


def forged_header(change: dict):
    def forge(meta: np.ndarray) -> bytes:
        header = json.loads(bytes(meta).decode()) | change
        return npy(np.frombuffer(json.dumps(header).encode(), dtype=np.uint8))
    return forge


@pytest.mark.parametrize("name, forge, message", [
    ("obs/rgb/00001", lambda a: npy(a.reshape(-1)[:64], shape=(10**13,)), "claims shape (10000000000000,)"),
    ("obs/depth/00000", lambda a: npy(a[:, :16, :16]), "has shape (4, 16, 16), expected (4, 32, 32)"),
    ("obs/joints/00000", lambda a: npy(a.astype(np.complex64)), "has dtype complex64, expected floats"),
    ("obs_action", lambda a: npy(np.where(a == a.max(), 7, a).astype(a.dtype)), "with an action outside 0..1"),
    ("meta", forged_header({"steps": None}), "header field steps is None"),
    ("meta", forged_header({"subtasks": [0, 3]}), "names a sub-task outside its plan"),
])
def test_a_forged_episode_member_is_one_error_line_naming_the_file(tmp_path, dataset, name, forge, message):
    root = copy_dataset(dataset, tmp_path / "ds")
    episode = root / Dataset(root).index()[1]["file"]
    forge_member(episode, name, forge)
    one_error_line(invoke("export", root, tmp_path / "out", code=1), f"episode file {episode}", message)
    assert not (tmp_path / "out").exists()


def test_an_export_to_a_path_with_brackets_prints_it_as_it_is(tmp_path, dataset):
    out = tmp_path / "a[b]" / "[red]x[/]"
    result = invoke("export", dataset, out)
    assert f"{out}: LeRobot dataset" in result.stdout.replace("\n", "")


@pytest.mark.parametrize("command", [EVALUATE, ["collect", "{tmp}/ds", *COLLECT]])
def test_a_ray_address_that_is_none_is_one_error_line(tmp_path, command):
    args = [str(a).format(tmp=tmp_path) for a in command]
    one_error_line(invoke(*args, "--ray", "bogus", *(["--out", tmp_path / "eval"] if args[0] == "evaluate" else []),
                          code=2), "--ray takes a Ray address", "'bogus'")
    assert list(tmp_path.iterdir()) == []


def test_a_linked_previous_checkpoint_in_a_run_folder_is_refused(tmp_path, untrained_runs):
    run = shutil.copytree(untrained_runs / "actor", tmp_path / "run")
    shutil.move(run / "model", tmp_path / "elsewhere")
    (run / ".model.old").symlink_to(tmp_path / "elsewhere")  # as a swap killed midway leaves it, but a link
    result = invoke(*EVALUATE, "--policy", "clap", "--planner", "oracle", "--actor", run, "--out", tmp_path / "eval",
                    code=2)
    one_error_line(result, "holds a link", ".model.old")


# --- a checkpoint from someone else: its configs typed and bounded, its weights complete and finite, before use

POLICY_OF = {"actor": ["--policy", "clap", "--planner", "oracle", "--actor"], "rvt2": ["--policy", "rvt2", "--checkpoint"],
             "planner": ["--policy", "clap", "--actor", "oracle", "--planner"]}


def evaluate_run(tmp_path, untrained_runs, kind: str, forge) -> tuple[Path, object]:
    """An evaluation of a copy of the untrained `kind` run that `forge(run)` changed first."""
    run = shutil.copytree(untrained_runs / kind, tmp_path / "run")
    forge(run)
    return run, runner.invoke(app, [str(a) for a in (*EVALUATE, *POLICY_OF[kind], run, "--out", tmp_path / "eval")])


def edit_json(name: str, change):
    def forge(run: Path) -> None:
        content = json.loads((run / name).read_text())
        change(content)
        (run / name).write_text(json.dumps(content))
    return forge


@pytest.mark.parametrize("kind, name, change, message", [
    ("actor", "model/config.json", lambda c: c["config"].update(view_size="112"), "config field view_size in {file} must"),
    ("actor", "model/config.json", lambda c: c["config"].update(width=[32]), "config field width in {file} must"),
    ("rvt2", "model/config.json", lambda c: c["config"].update(width=10**9), "{file} value: width must lie in 1..4096"),
    ("planner", "config.json", lambda c: c["job"]["planner"].update(image_size="56"), "config field image_size in {file}"),
    ("planner", "model/pointer_head.json", lambda c: c.update(dim=[64]), "config field dim in {file} must"),
    ("planner", "model/pointer_head.json", lambda c: c.update(dim=10**9), "{file} value: dim must lie in 1..4096"),
    ("planner", "model/config.json", lambda c: c["text_config"].update(hidden_size="128"), "{file} is not a valid model"),
    ("planner", "model/config.json", lambda c: c["text_config"].update(intermediate_size=10**9),
     "model.safetensors holds 845248 weights, but the model its config.json describes has"),
])
def test_a_checkpoint_config_with_text_a_list_or_an_absurd_size_is_one_error_line(tmp_path, untrained_runs, kind, name,
                                                                                   change, message):
    run, result = evaluate_run(tmp_path, untrained_runs, kind, edit_json(name, change))
    assert result.exit_code in (1, 2), result.output
    one_error_line(result, message.format(file=run / name))


def edit_weights(name: str, change):
    def forge(run: Path) -> None:
        from safetensors.torch import load_file, save_file

        tensors = load_file(run / name)
        change(tensors, sorted(tensors)[3])
        save_file(tensors, run / name, metadata={"format": "pt"})
    return forge


def poison(tensors, key):
    tensors[key] = tensors[key].clone()
    tensors[key].view(-1)[0] = float("nan")


@pytest.mark.parametrize("kind, name, change, message", [
    ("planner", "model/model.safetensors", lambda t, k: t.pop(k),  # before: loaded, the tensor at random
     "{file} holds 796096 weights, but the model its config.json describes has 845248"),
    ("planner", "model/model.safetensors", lambda t, k: t.update({"renamed": t.pop(k)}), "{file} does not fit the model"),
    ("planner", "model/model.safetensors", poison, "{run}/model holds NaN or infinite weights"),
    ("planner", "model/pointer_head.safetensors", poison, "{run}/model holds NaN or infinite weights (head."),
    ("actor", "model/model.safetensors", poison, "{file} holds NaN or infinite weights"),
    ("rvt2", "model/model.safetensors", poison, "{file} holds NaN or infinite weights"),
    ("rvt2", "model/model.safetensors", lambda t, k: t.pop(k), "{file} does not fit the model its config.json describes: "
                                                               "1 tensors missing"),
])
def test_checkpoint_weights_missing_extra_or_not_finite_are_refused_at_load(tmp_path, untrained_runs, kind, name, change,
                                                                           message):
    run, result = evaluate_run(tmp_path, untrained_runs, kind, edit_weights(name, change))
    assert result.exit_code == 1, result.output
    one_error_line(result, message.format(file=run / name, run=run))
