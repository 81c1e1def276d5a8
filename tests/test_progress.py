"""Progress while a command runs: a redrawn bar on a terminal, plain lines elsewhere, the time
left in both, nothing with --quiet."""

import io

from mtg_mujoco.cli import run_main
from mtg_mujoco.progress import Progress, clock


class Terminal(io.StringIO):
    def isatty(self):
        return True


def test_plain_lines_say_each_quarter_with_the_time_left():
    out = io.StringIO()
    p = Progress(["adaptive", "uniform"], out)
    for f in (0.1, 0.3, 0.6, 0.8, 1.0):
        p([f, f / 2])
    lines = out.getvalue().splitlines()
    assert lines[0].startswith("adaptive: 25% (") and "left)" in lines[0]
    assert "adaptive: done (" in out.getvalue() and "uniform: 50% (" in out.getvalue()
    assert sum(line.startswith("adaptive") for line in lines) == 4  # 25, 50, 75%, done


def test_a_study_of_many_runs_says_each_tenth():
    out = io.StringIO()
    p = Progress(stream=out)
    for n in range(21):
        p([1.0] * n + [0.0] * (20 - n))
    lines = out.getvalue().splitlines()
    assert len(lines) == 11 and lines[0].startswith("1/20 runs done")  # the first, each tenth
    assert lines[-1].startswith("20/20 runs done")


def test_a_terminal_gets_one_line_redrawn_with_bars():
    out = Terminal()
    p = Progress(["adaptive"], out)
    p([0.5])
    p([1.0])
    p.end()
    text = out.getvalue()
    assert text.startswith("\radaptive [######------]  50%") and "left" in text
    assert text.endswith("\n") and text.count("\n") == 1


def test_quiet_says_nothing():
    out = Terminal()
    p = Progress(["adaptive"], out, quiet=True)
    p([0.5])
    p.end()
    assert out.getvalue() == ""


def test_clock():
    assert (clock(42.4), clock(185), clock(3720)) == ("42 s", "3 min 05 s", "1 h 02 min")


def test_a_run_says_how_far_it_is_unless_quiet(tmp_path, capsys):
    fast = ["--no-video", "--set", "duration=20", "--set", "dynamics.backend=ideal", "--jobs",
            "1"]
    assert run_main(["static", "--out", str(tmp_path / "a"), *fast]) == 0
    err = capsys.readouterr().err
    assert "adaptive: 25% (" in err and "left)" in err and "uniform: done (" in err
    assert run_main(["static", "--out", str(tmp_path / "b"), *fast, "--quiet"]) == 0
    captured = capsys.readouterr()
    assert captured.err == "" and "run folder:" in captured.out
