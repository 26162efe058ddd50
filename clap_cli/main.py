"""The `clap` command: argument parsing, rich output and exit codes; the work happens in clap_core."""

from __future__ import annotations

import functools
from pathlib import Path
from typing import Optional

import typer
from rich.console import Console
from rich.progress import (BarColumn, MofNCompleteColumn, Progress, ProgressColumn, TextColumn, TimeElapsedColumn,
                           TimeRemainingColumn)
from rich.table import Table

from clap_core.errors import ClapError

app = typer.Typer(add_completion=False, pretty_exceptions_enable=False, no_args_is_help=True,
                  help="CLAP: coarse-to-fine manipulation with language-aligned 3D keypoints, on GemBench rebuilt in PyBullet.")
console = Console()
err_console = Console(stderr=True)


def user_errors(fn):
    """Errors a user can cause end in one clear message and a non-zero exit, never a traceback."""
    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        try:
            return fn(*args, **kwargs)
        except ClapError as e:
            err_console.print(f"[bold red]error:[/] {e}")
            raise typer.Exit(e.exit_code)
        except KeyboardInterrupt:
            err_console.print("[yellow]interrupted[/]: finished work is on disk; rerun the same command to resume")
            raise typer.Exit(130)
    return wrapper


def split_names(values: Optional[list[str]]) -> tuple[str, ...]:
    """`--tasks a,b --tasks c` -> (a, b, c)."""
    return tuple(n.strip() for v in values or () for n in v.split(",") if n.strip())


class EpisodesPerMinute(ProgressColumn):
    def render(self, task):
        return f"{task.speed * 60:.1f} ep/min" if task.speed else "- ep/min"


def progress_bar() -> Progress:
    return Progress(TextColumn("[bold]{task.description}"), BarColumn(), MofNCompleteColumn(),
                    TextColumn("{task.fields[status]}"), EpisodesPerMinute(), TimeElapsedColumn(),
                    TextColumn("ETA"), TimeRemainingColumn(), console=console)


@app.command()
@user_errors
def tasks(level: Optional[str] = typer.Option(None, help="train | l1 | l2 | l3 | l4 (default: every implemented variation)")):
    """List task variations and their first instruction."""
    from clap_core.tasks.registry import all_variations, level_variations, make_task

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
    level: Optional[str] = typer.Option(None, help="train (default) | l1 | l2 | l3 | l4"),
    tasks: Optional[list[str]] = typer.Option(None, "--tasks", help="variations or task names, comma separated"),
    episodes_per_variation: Optional[int] = typer.Option(None, help="episodes per variation (default 20)"),
    seed: Optional[int] = typer.Option(None, help="first seed; episode i uses seed + i (default 0)"),
    workers: Optional[int] = typer.Option(None, help="worker processes, each with its own PyBullet client"),
    image_size: Optional[int] = typer.Option(None, help="camera resolution in pixels (default 256)"),
    followup_observations: Optional[int] = typer.Option(None, help="m: observations kept after each keyframe (default 5)"),
    object_scenes: Optional[int] = typer.Option(None, help="record N object-position scenes per variation instead of demonstrations"),
    config: Optional[Path] = typer.Option(None, help="YAML file with CollectConfig fields; flags override it"),
):
    """Record expert demonstrations (successful episodes only), or object-position scenes, into a dataset folder."""
    from clap_core.config import resolve_config
    from clap_core.data.collect import CollectConfig, collect as run_collect

    cfg = resolve_config(CollectConfig, config, level=level, tasks=split_names(tasks) or None,
                         episodes_per_variation=episodes_per_variation, seed=seed, workers=workers,
                         image_size=image_size, followup_observations=followup_observations,
                         object_scenes=object_scenes)
    total, outcomes = run_collect(out_dir, cfg)
    kept, failed = 0, []
    with progress_bar() as progress:
        bar = progress.add_task("collect", total=total, status="")
        for outcome in outcomes:
            if outcome.success:
                kept += 1
            else:
                failed.append(outcome)
            progress.update(bar, advance=1, status=f"kept {kept} failed {len(failed)}")
    for f in failed:
        console.print(f"[yellow]no record[/] {f.variation} seed {f.seed}: {f.reason}")
    what = "object scenes" if cfg.object_scenes else "episodes"
    console.print(f"{out_dir}: {kept} new {what} kept, {len(failed)} failed"
                  + ("; nothing left to do" if total == 0 else ""))


@app.command()
@user_errors
def rollout(
    task: str = typer.Option(..., help="variation id, task name or free text, e.g. 'open drawer'"),
    policy: str = typer.Option("expert", help="expert"),
    seed: int = typer.Option(0, help="scene seed"),
    max_steps: int = typer.Option(25, min=1, help="at most this many keyframe actions"),
    render: Optional[Path] = typer.Option(None, help="write an mp4 of the episode here"),
    camera: str = typer.Option("front", help="camera for the video"),
    fps: int = typer.Option(20, min=1, max=240, help="video frames per simulated second"),
    video_size: int = typer.Option(256, min=16, max=1024, help="video resolution in pixels"),
):
    """Run one episode, print success and the steps taken, optionally write a video."""
    from clap_core.evaluation.episode import run_episode
    from clap_core.evaluation.video import VideoRecorder
    from clap_core.policy.registry import make_policy
    from clap_core.sim.cameras import STATIC_CAMERAS
    from clap_core.tasks.env import TaskEnv
    from clap_core.tasks.registry import resolve

    if camera not in STATIC_CAMERAS:
        raise ClapError(f"unknown camera {camera!r}; choose one of {', '.join(STATIC_CAMERAS)}")
    variation = resolve(task)
    chosen = make_policy(policy)
    env = TaskEnv(variation)
    video = VideoRecorder(env, camera, fps, video_size) if render else None
    result = run_episode(env, chosen, seed, max_steps, after_reset=video.attach if video else None)
    console.print(f"[bold]{variation}[/] seed {seed}: \"{env.instruction}\"")
    for i, step in enumerate(result.step_instructions, 1):
        console.print(f"  {i:2d}. {step}")
    verdict = "[green]success[/]" if result.success else f"[red]failure[/] ({result.reason})"
    console.print(f"{verdict} in {result.steps} steps, {result.wall_time_s:.1f} s")
    if video:
        video.write(render)
        console.print(f"video: {render} ({len(video.frames)} frames)")
    env.close()


def _not_yet(what: str, issue: str):
    err_console.print(f"[yellow]{what} is not implemented yet[/] ({issue}).")
    raise typer.Exit(1)


@app.command("finetune-planner", context_settings={"allow_extra_args": True, "ignore_unknown_options": True})
def finetune_planner():
    """Fine-tune the coarse task planner (VLM + LoRA) on a dataset. Not implemented yet."""
    _not_yet("finetune-planner", "the coarse task planner issue")


@app.command("train-actor", context_settings={"allow_extra_args": True, "ignore_unknown_options": True})
def train_actor():
    """Train the fine-grained action predictor on a dataset. Not implemented yet."""
    _not_yet("train-actor", "the action predictor issue")


@app.command()
@user_errors
def evaluate(
    level: Optional[str] = typer.Option(None, help="train (default) | l1 | l2 | l3 | l4"),
    tasks: Optional[list[str]] = typer.Option(None, "--tasks", help="variations or task names, comma separated"),
    policy: Optional[str] = typer.Option(None, help="expert (default)"),
    seeds: Optional[str] = typer.Option(None, help="test seeds, comma separated (default 200,300,400,500,600)"),
    episodes: Optional[int] = typer.Option(None, help="episodes per variation and seed (default 20)"),
    max_steps: Optional[int] = typer.Option(None, help="keyframe actions per episode at most (default 25)"),
    workers: Optional[int] = typer.Option(None, help="worker processes, each with its own PyBullet client"),
    videos: Optional[int] = typer.Option(None, help="keep mp4s of the first K episodes per variation"),
    image_size: Optional[int] = typer.Option(None, help="camera resolution the policy sees (default 256)"),
    out: Optional[Path] = typer.Option(None, help="results folder (default runs/eval/POLICY-LEVEL); resumed if it exists"),
    config: Optional[Path] = typer.Option(None, help="YAML file with EvalConfig fields; flags override it"),
):
    """Score a policy with GemBench's protocol; results resume after an interruption."""
    from clap_core.config import resolve_config
    from clap_core.evaluation.protocol import EvalConfig, evaluate as run_evaluate
    from clap_core.evaluation.summary import PLOT, SUMMARY, write_summary

    try:
        seed_list = tuple(int(s) for s in seeds.split(",")) if seeds else None
    except ValueError:
        raise ClapError(f"--seeds takes integers separated by commas, got {seeds!r}") from None
    cfg = resolve_config(EvalConfig, config, level=level, tasks=split_names(tasks) or None, policy=policy,
                         seeds=seed_list, episodes=episodes, max_steps=max_steps, workers=workers, videos=videos,
                         image_size=image_size)
    out = out or Path("runs/eval") / f"{cfg.policy}-{'custom' if cfg.tasks else cfg.level}"
    total, results = run_evaluate(out, cfg)
    done = succeeded = 0
    with progress_bar() as progress:
        bar = progress.add_task("evaluate", total=total, status="")
        for result, _ in results:
            done += 1
            succeeded += result.success
            progress.update(bar, advance=1, status=f"success {succeeded / done:.0%}")
    summary = write_summary(out)
    table = Table(title=f"{cfg.policy}: success rate over seeds {', '.join(map(str, cfg.seeds))}")
    for column in ("variation", "level", "mean", "std"):
        table.add_column(column, justify="left" if column in ("variation", "level") else "right")
    for vid, row in summary["variations"].items():
        table.add_row(vid, row["level"], f"{100 * row['mean']:.1f}", f"{100 * row['std']:.1f}")
    for lvl, row in summary["levels"].items():
        table.add_row(f"[bold]{lvl} ({row['variations']} variations)[/]", lvl, f"[bold]{100 * row['mean']:.1f}[/]",
                      f"{100 * row['std']:.1f}")
    console.print(table)
    console.print(f"results: {out / 'results.jsonl'}, summary: {out / SUMMARY}, plot: {out / PLOT}")


if __name__ == "__main__":
    app()
