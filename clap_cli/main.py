"""The `clap` command: argument parsing, rich output and exit codes; the work happens in clap_core.

Exit codes: 0 done; 1 a failure while running (corrupt data, a simulator or disk error); 2 a usage error
(an option, value, name, config file or output path that cannot be used; nothing has been written);
130 interrupted (Ctrl-C); 143 terminated (SIGTERM, `kill PID`: the workers stop with it). Every error is one
line on stderr, never a traceback. User input is checked by
`clap_core.validation`, which every subcommand and config uses. Text that comes from the user or the
work (instructions, paths, failure reasons) is escaped before it meets rich's markup: "[/]" is text."""

from __future__ import annotations

import functools
import os
import re
import signal
import sys
import threading
from pathlib import Path
from typing import Optional

import typer
from rich.console import Console
from rich.markup import escape
from rich.table import Table
from rich.text import Text

try:  # typer >= 0.29 parses with its own copy of click
    from typer import _click as click
except ImportError:
    import click

from clap_cli import train as train_commands
from clap_cli.progress import ProgressLine
from clap_core.errors import ClapError, UsageError
from clap_core.validation import (LEVEL_FORMS, check_seed, check_video_path, parse_level, parse_names, parse_seed_list,
                                  resolve_device)

console = Console()
err_console = Console(stderr=True)
if not sys.stderr.isatty():  # in a log file the libraries' bars (transformers' "Loading weights" for every model
    os.environ.setdefault("HF_HUB_DISABLE_PROGRESS_BARS", "1")  # a worker loads, downloads) are lines of noise


def print_error(message: str) -> None:
    """One line, whatever the terminal's width or the characters in the message (paths with [brackets])."""
    err_console.print(Text.assemble(("error: ", "bold red"), re.sub(r"\s+", " ", str(message)).strip()),
                      soft_wrap=True)


class Terminated(KeyboardInterrupt):
    """SIGTERM (`kill PID`) raised in the main process, so that the command stops as Ctrl-C stops it: its
    workers are ended and finished work stays on disk."""


def _terminate(signum, frame):
    signal.signal(signal.SIGTERM, signal.SIG_IGN)  # a second one must not cut the workers' shutdown short
    raise Terminated()


class OneLineErrors(typer.core.TyperGroup):
    """Click's own usage errors (a missing option, a value out of range, an unknown flag) as one line and
    exit code 2, like the errors the commands raise, instead of a usage box."""

    def main(self, args=None, prog_name=None, complete_var=None, standalone_mode=True, **extra):
        if not standalone_mode:
            return super().main(args, prog_name, complete_var, standalone_mode=False, **extra)
        if threading.current_thread() is threading.main_thread():
            signal.signal(signal.SIGTERM, _terminate)
        try:
            code = super().main(args, prog_name, complete_var, standalone_mode=False, **extra)
        except click.exceptions.NoArgsIsHelpError as e:
            click.echo(e.ctx.get_help())
            sys.exit(e.exit_code)
        except click.ClickException as e:
            command = f" (see `{e.ctx.command_path} --help`)" if getattr(e, "ctx", None) is not None else ""
            print_error(e.format_message() + command)
            sys.exit(e.exit_code)
        except typer.Abort:
            print_error("aborted")
            sys.exit(1)
        sys.exit(code if isinstance(code, int) else 0)


app = typer.Typer(cls=OneLineErrors, add_completion=False, pretty_exceptions_enable=False, no_args_is_help=True,
                  help="CLAP: coarse-to-fine manipulation with language-aligned 3D keypoints, on GemBench rebuilt in PyBullet.")


def user_errors(fn):
    """Errors a user can cause end in one clear message and a non-zero exit, never a traceback."""
    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        try:
            return fn(*args, **kwargs)
        except ClapError as e:
            print_error(str(e))
            raise typer.Exit(e.exit_code)
        except KeyboardInterrupt as e:
            what, code = ("terminated", 143) if isinstance(e, Terminated) else ("interrupted", 130)
            err_console.print(f"[yellow]{what}[/]: finished work is on disk; rerun the same command to resume")
            raise typer.Exit(code)
    return wrapper


PLANNER_OPTION = typer.Option(None, help="clap: the planner's run folder (`clap finetune-planner`), or oracle "
                                         "(the expert's step and keypoint: scores the actor alone)")
ACTOR_OPTION = typer.Option(None, help="clap: the actor's run folder (`clap train-actor`), or oracle "
                                     "(the expert's action at the planner's keypoint: scores the planner alone)")
CHECKPOINT_OPTION = typer.Option(None, help="rvt2: the baseline's run folder (`clap train-actor --baseline rvt2`)")
DEVICE_OPTION = typer.Option("auto", help="where the policy's models run: auto (CUDA if there is one) | cpu | cuda")
DECODING_HELP = ("clap: the planner's decoding: grammar (constrained to the answer's grammar, every answer parses) "
                 "| free (plain generation, strict parsing: measures the raw parse rate)")
RENDERER_HELP = ("what draws the camera images: tiny (PyBullet's CPU renderer) | egl (its EGL plugin: OpenGL on a "
                 "GPU, else a software rasteriser); their pixels differ, so it is recorded")
LEVEL_HELP = f"GemBench level: {LEVEL_FORMS} (default train); exclusive with --tasks"
TASKS_HELP = "variations or task names, comma separated; exclusive with --level"
RAY_HELP = ("run the units as Ray tasks at this Ray address instead of --workers: local (a Ray on this machine), "
            "auto (the cluster this machine joined with `ray start`), ray://HEAD:10001 (Ray Client)")


@app.command()
@user_errors
def tasks(level: Optional[str] = typer.Option(None, help=f"{LEVEL_FORMS} (default: every implemented variation)")):
    """List task variations and their first instruction."""
    from clap_core.tasks.registry import all_variations, level_variations, make_task

    level = parse_level(level) if level is not None else None
    ids = list(level_variations(level)) if level else all_variations()
    table = Table(title=f"GemBench variations ({level or 'all implemented'}: {len(ids)})")
    table.add_column("variation", style="cyan")
    table.add_column("instruction")
    for vid in ids:
        table.add_row(vid, make_task(vid).instructions()[0])
    console.print(table)


@app.command()
@user_errors
def collect(
    out_dir: Path = typer.Argument(..., help="dataset folder (created, or resumed if it exists)"),
    level: Optional[str] = typer.Option(None, help=LEVEL_HELP),
    tasks: Optional[list[str]] = typer.Option(None, "--tasks", help=TASKS_HELP),
    episodes_per_variation: Optional[int] = typer.Option(None, help="episodes per variation (default 20)"),
    seed: Optional[int] = typer.Option(None, help="first seed; episode i uses seed + i (default 0)"),
    workers: Optional[int] = typer.Option(None, help="worker processes, each with its own PyBullet client"),
    image_size: Optional[int] = typer.Option(None, help="camera resolution in pixels (default 256)"),
    renderer: Optional[str] = typer.Option(None, help=RENDERER_HELP + " (default tiny)"),
    followup_observations: Optional[int] = typer.Option(None, help="m: observations kept after each keyframe (default 5)"),
    object_scenes: Optional[int] = typer.Option(None, help="record N object-position scenes per variation instead of demonstrations"),
    library_scenes: Optional[int] = typer.Option(None, help="record N object-position scenes of the object library "
                                                            "(random objects in the colours the training variations "
                                                            "show them in, no task: the "
                                                            "planner's grounding corpus) instead"),
    ray: Optional[str] = typer.Option(None, help=RAY_HELP + "; the folder must be one every node mounts"),
    config: Optional[Path] = typer.Option(None, help="YAML file with CollectConfig fields; flags override it"),
):
    """Record expert demonstrations (successful episodes only), or object-position scenes, into a dataset folder."""
    from clap_core.config import resolve_config
    from clap_core.data.collect import CollectConfig, collect as run_collect

    cfg = resolve_config(CollectConfig, config, level=level, tasks=parse_names(tasks),
                         episodes_per_variation=episodes_per_variation, seed=seed, workers=workers,
                         image_size=image_size, renderer=renderer, followup_observations=followup_observations,
                         object_scenes=object_scenes, library_scenes=library_scenes,
                         ray=ray)
    def report_damaged(file: str, why: str) -> None:
        console.print(Text.assemble(("damaged ", "yellow"), f"{file}: {why}; recording it again"), soft_wrap=True)

    total, outcomes = run_collect(out_dir, cfg, on_damaged=report_damaged)
    kept, failed = 0, []
    with ProgressLine(console, "collect", per_minute="ep") as line:
        for outcome in outcomes:
            if outcome.success:
                kept += 1
            else:
                failed.append(outcome)
            line.update(kept + len(failed), total, f"kept {kept} failed {len(failed)}")
    for f in failed:
        console.print(f"[yellow]no record[/] {f.variation} seed {f.seed}: {escape(f.reason)}", soft_wrap=True)
    what = "object scenes" if cfg.kind == "object_scenes" else "episodes"
    console.print(f"{escape(str(out_dir))}: {kept} new {what} kept, {len(failed)} failed"
                  + ("; nothing left to do" if total == 0 else ""), soft_wrap=True)


@app.command()
@user_errors
def rollout(
    task: str = typer.Option(..., help="variation id, task name or free text, e.g. 'open drawer'"),
    policy: Optional[str] = typer.Option(None, help="expert | clap | rvt2 (default: clap with --planner/--actor, "
                                                    "rvt2 with --checkpoint, else the scripted expert)"),
    planner: Optional[str] = PLANNER_OPTION,
    actor: Optional[str] = ACTOR_OPTION,
    checkpoint: Optional[str] = CHECKPOINT_OPTION,
    device: str = DEVICE_OPTION,
    decoding: str = typer.Option("grammar", help=DECODING_HELP),
    seed: int = typer.Option(0, help="scene seed (>= 0)"),
    max_steps: int = typer.Option(25, min=1, help="at most this many keyframe actions"),
    render: Optional[Path] = typer.Option(None, help="write a video of the episode here (.mp4, .mkv, .mov, .avi)"),
    camera: str = typer.Option("overview", help="camera for the video: overview (sees the arm and the objects' "
                                                "robot-facing side), front, left_shoulder, right_shoulder, wrist"),
    fps: int = typer.Option(20, min=1, max=240, help="video frames per simulated second"),
    video_size: int = typer.Option(256, min=16, max=1024, help="video resolution in pixels"),
    image_size: Optional[int] = typer.Option(None, min=16, max=1024, help="camera resolution the policy sees (default: "
                                             "its training data's, 256 for the expert; another size is refused)"),
    renderer: Optional[str] = typer.Option(None, help=RENDERER_HELP + " (default: the policy's training data's, tiny "
                                           "for the expert; another renderer is refused)"),
    save_clouds: Optional[Path] = typer.Option(None, help="write each step's fused point cloud and keypoint here as "
                                                          "PLY files (open3d, MeshLab); a new or empty folder"),
):
    """Run one episode, print success and the steps taken, optionally write a video (with a trained CLAP
    policy: beside the camera, the planner's three views with its keypoint and step instruction) and each
    step's point cloud with its keypoint."""
    from clap_core.evaluation.clouds import CloudRecorder, check_clouds_dir
    from clap_core.evaluation.episode import run_episode
    from clap_core.planner.decoding import check_decoding
    from clap_core.evaluation.video import VideoRecorder
    from clap_core.policy.registry import POLICIES, make_policy
    from clap_core.sim.cameras import STATIC_CAMERAS
    from clap_core.sim.cameras import CameraConfig
    from clap_core.tasks.env import EnvConfig, TaskEnv
    from clap_core.tasks.registry import resolve_with_reason

    from clap_core.policy.registry import policy_cameras
    from clap_core.sim.world import check_renderer

    check_seed(seed, "--seed")
    if camera not in STATIC_CAMERAS:
        raise UsageError(f"unknown camera {camera!r}; choose one of {', '.join(STATIC_CAMERAS)}")
    if render is not None:
        check_video_path(render)
    if save_clouds is not None:
        check_clouds_dir(save_clouds)
    policy = policy or ("clap" if planner or actor else "rvt2" if checkpoint else "expert")
    if policy not in POLICIES:
        raise UsageError(f"unknown policy {policy!r}; available: {', '.join(POLICIES)}")
    variation, reason = resolve_with_reason(task)
    check_decoding(decoding)
    runs = {"planner": planner, "actor": actor, "checkpoint": checkpoint}
    cameras = policy_cameras(policy, runs, {"image_size": image_size, "renderer": renderer})
    image_size, renderer = cameras["image_size"], cameras["renderer"]
    check_renderer(renderer)  # before the models load
    device = resolve_device(device)
    chosen = make_policy(policy, device=device, decoding=decoding, planner=planner, actor=actor, checkpoint=checkpoint)
    if policy == "expert":
        console.print("no checkpoints given (--planner/--actor or --checkpoint): running the scripted expert",
                      soft_wrap=True)
    if reason is not None:
        console.print(Text(f"{'free text' if reason.free_text else 'task'} read as {reason.explain()}"), soft_wrap=True)
    # free text goes to the policy as typed; the scene is the closest variation's
    told = task if reason is not None and reason.free_text and policy != "expert" else None
    env = TaskEnv(variation, EnvConfig(cameras=CameraConfig(image_size), renderer=renderer))
    video = VideoRecorder(env, camera, fps, video_size, panel=chosen.video_panel) if render else None
    clouds = CloudRecorder(save_clouds, env, chosen) if save_clouds else None
    result = run_episode(env, chosen, seed, max_steps, after_reset=video.attach if video else None, instruction=told,
                         on_act=clouds)
    if video:
        video.write(render)  # the work first, then the report
    console.print(f"[bold]{variation}[/] seed {seed}: \"{escape(told or env.instruction)}\"", soft_wrap=True)
    for i, step in enumerate(result.step_instructions, 1):
        console.print(f"  {i:2d}. {escape(step)}", soft_wrap=True)
    verdict = "[green]success[/]" if result.success else f"[red]failure[/] ({escape(result.reason)})"
    console.print(f"{verdict} in {result.steps} steps, {result.wall_time_s:.1f} s", soft_wrap=True)
    if video:
        console.print(f"video: {escape(str(render))} ({len(video.frames)} frames)", soft_wrap=True)
    if clouds:
        console.print(f"clouds: {escape(str(save_clouds))} ({clouds.steps} steps: stepNN_cloud.ply, stepNN_keypoint.ply, "
                      f"steps.jsonl)", soft_wrap=True)
    env.close()


EXPORT_FORMATS = ("lerobot",)


@app.command()
@user_errors
def export(
    data_dir: Path = typer.Argument(..., help="dataset folder written by `clap collect`"),
    out: Path = typer.Argument(..., help="new folder for the exported dataset (must not hold anything)"),
    format: str = typer.Option("lerobot", "--format", help="lerobot: a LeRobot dataset, format v3.0 (parquet "
                                                         "frames, an mp4 per camera, meta/)"),
):
    """Export a dataset's expert episodes for other frameworks' loaders."""
    import json

    from clap_core.data.lerobot_format import export_lerobot

    if format not in EXPORT_FORMATS:
        raise UsageError(f"unknown export format {format!r}; available: {', '.join(EXPORT_FORMATS)}")
    total, written = export_lerobot(data_dir, out)
    with ProgressLine(console, "export", per_minute="ep") as line:
        for done, _ in enumerate(written, 1):
            line.update(done, total)
    info = json.loads((out / "meta" / "info.json").read_text())
    console.print(Text(f"{out}: LeRobot dataset {info['codebase_version']}, {info['total_episodes']} episodes, "
                       f"{info['total_frames']} frames, {info['total_tasks']} tasks"), soft_wrap=True)


app.command("finetune-planner")(user_errors(train_commands.finetune_planner))
app.command("train-actor")(user_errors(train_commands.train_actor))


@app.command()
@user_errors
def evaluate(
    level: Optional[str] = typer.Option(None, help=LEVEL_HELP),
    tasks: Optional[list[str]] = typer.Option(None, "--tasks", help=TASKS_HELP),
    policy: Optional[str] = typer.Option(None, help="expert (default) | clap | rvt2"),
    planner: Optional[str] = PLANNER_OPTION,
    actor: Optional[str] = ACTOR_OPTION,
    checkpoint: Optional[str] = CHECKPOINT_OPTION,
    device: Optional[str] = typer.Option(None, help="where the policy's models run: auto (default: CUDA if there is "
                                                    "one) | cpu | cuda"),
    decoding: Optional[str] = typer.Option(None, help=DECODING_HELP + " (default grammar)"),
    seeds: Optional[str] = typer.Option(None, help="test seeds, distinct, >= 0, comma separated (default 200,300,400,500,600)"),
    episodes: Optional[int] = typer.Option(None, help="episodes per variation and seed (default 20); more than a "
                                                       "finished --out holds extend it, as do new seeds"),
    max_steps: Optional[int] = typer.Option(None, help="keyframe actions per episode at most (default 25)"),
    workers: Optional[int] = typer.Option(None, help="worker processes, each with its own PyBullet client"),
    ray: Optional[str] = typer.Option(None, help=RAY_HELP + "; one task per (seed, variation)"),
    model_servers: Optional[int] = typer.Option(None, help="with --ray and a learned policy: Ray actors holding its "
                                                "models for every task, batching their forwards (default: one per GPU "
                                                "with --device cuda, one on cpu; 0: each task loads its own)"),
    videos: Optional[int] = typer.Option(None, help="keep mp4s of the first K episodes per variation"),
    image_size: Optional[int] = typer.Option(None, help="camera resolution the policy sees (default: its training "
                                                         "data's, 256 for the expert; another size is refused)"),
    renderer: Optional[str] = typer.Option(None, help=RENDERER_HELP + " (default: the policy's training data's, tiny "
                                           "for the expert; another renderer is refused)"),
    out: Optional[Path] = typer.Option(None, help="results folder (default runs/eval/POLICY-LEVEL); resumed, or extended to more "
                                                    "episodes or seeds, if it exists"),
    config: Optional[Path] = typer.Option(None, help="YAML file with EvalConfig fields; flags override it"),
):
    """Score a policy with GemBench's protocol; results resume after an interruption."""
    from clap_core.config import resolve_config
    from clap_core.evaluation.protocol import EvalConfig, evaluate as run_evaluate, units_of
    from clap_core.evaluation.summary import PLOT, SUMMARY, write_summary

    cfg = resolve_config(EvalConfig, config, level=level, tasks=parse_names(tasks), policy=policy,
                         seeds=parse_seed_list(seeds), episodes=episodes, max_steps=max_steps, workers=workers, videos=videos,
                         image_size=image_size, renderer=renderer, planner=planner, actor=actor, checkpoint=checkpoint,
                         device=device, decoding=decoding, ray=ray, model_servers=model_servers)
    out = out or Path("runs/eval") / f"{cfg.policy}-{'custom' if cfg.tasks else cfg.level}"
    def report(message: str) -> None:
        console.print(Text.assemble(("repaired ", "yellow"), message), soft_wrap=True)

    total, results = run_evaluate(out, cfg, report=report)
    done = succeeded = 0
    with ProgressLine(console, "evaluate", per_minute="ep") as line:
        for result, _ in results:
            done += 1
            succeeded += result.success
            line.update(done, total, f"success {succeeded / done:.0%}")
    summary = write_summary(out, units_of(cfg))
    table = Table(title=f"{cfg.policy}: success rate over seeds {', '.join(map(str, cfg.seeds))}")
    for column in ("variation", "level", "mean", "std"):
        table.add_column(column, justify="left" if column in ("variation", "level") else "right")
    for vid, row in summary["variations"].items():
        table.add_row(vid, row["level"], f"{100 * row['mean']:.1f}", f"{100 * row['std']:.1f}")
    for lvl, row in summary["levels"].items():
        table.add_row(f"[bold]{lvl} ({row['variations']} variations)[/]", lvl, f"[bold]{100 * row['mean']:.1f}[/]",
                      f"{100 * row['std']:.1f}")
    if summary["average"] is not None:
        table.add_row("[bold]average (mean of L1-L4)[/]", "all", f"[bold]{100 * summary['average']:.1f}[/]", "")
    console.print(table)
    console.print(f"results: {escape(str(out / 'results.jsonl'))}, summary: {escape(str(out / SUMMARY))}, "
                  f"plot: {escape(str(out / PLOT))}", soft_wrap=True)


if __name__ == "__main__":
    app()
