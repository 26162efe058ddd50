import io

from rich.console import Console

from clap_cli import progress
from clap_cli.progress import ProgressLine


def run(console: Console, statuses: list[str]) -> str:
    with ProgressLine(console, "evaluate [l2]", per_minute="ep") as line:
        for done, status in enumerate(statuses, 1):
            line.update(done, len(statuses), status)
    return console.file.getvalue()


def test_in_a_log_file_a_plain_line_comes_every_interval_and_at_the_end(monkeypatch):
    monkeypatch.setattr(progress, "PLAIN_EVERY_S", 0.0)
    lines = run(Console(file=io.StringIO(), width=200), ["success 100%", "success 50%"]).splitlines()
    assert [line.split(",")[0] for line in lines] == ["evaluate [l2] 1/2 success 100%", "evaluate [l2] 2/2 success 50%",
                                                      "evaluate [l2] 2/2 success 50%"]  # the last, at the end
    assert all(" ep/min, 0:00:0" in line and line.endswith(" elapsed") for line in lines)


def test_within_the_interval_only_the_last_line_is_printed():
    lines = run(Console(file=io.StringIO(), width=200), ["a", "b", "c"]).splitlines()
    assert len(lines) == 1 and lines[0].startswith("evaluate [l2] 3/3 c, ")


def test_a_failed_command_prints_no_closing_line():
    console = Console(file=io.StringIO(), width=200)
    try:
        with ProgressLine(console, "collect") as line:
            line.update(1, 4, "kept 1")
            raise RuntimeError("worker died")
    except RuntimeError:
        pass
    assert console.file.getvalue() == ""


def test_on_a_terminal_it_is_a_bar_not_lines(monkeypatch):
    monkeypatch.setattr(progress, "PLAIN_EVERY_S", 0.0)
    out = run(Console(file=io.StringIO(), width=120, force_terminal=True), ["success 100%", "success 50%"])
    assert "━" in out and "2/2" in out and " elapsed" not in out
