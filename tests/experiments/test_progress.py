"""Progress lines in a log (a stream that is not a terminal), with a fake clock."""

import io

from experiments.progress import LogProgress, duration, is_terminal, progress, track


class FakeClock:
    def __init__(self) -> None:
        self.now = 100.0

    def __call__(self) -> float:
        return self.now


class Tty(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_a_line_per_finished_job_with_done_total_elapsed_and_eta():
    clock, out = FakeClock(), io.StringIO()
    bar = LogProgress(4, "run", "jobs", out, per_item=True, clock=clock)
    for _ in range(4):
        clock.now += 30.0
        bar.set_postfix_str("frames 10/40")
        bar.update(1)
    lines = out.getvalue().splitlines()
    assert lines == [
        # 30 s per job: 3 jobs left -> 90 s.
        "run: 1/4 jobs (25%), elapsed 30s, ETA 1m30s, frames 10/40",
        "run: 2/4 jobs (50%), elapsed 1m00s, ETA 1m00s, frames 10/40",
        "run: 3/4 jobs (75%), elapsed 1m30s, ETA 30s, frames 10/40",
        "run: 4/4 jobs (100%), elapsed 2m00s, frames 10/40",
    ]


def test_a_line_every_30_s_and_at_the_end_when_not_per_item():
    clock, out = FakeClock(), io.StringIO()
    bar = LogProgress(100, "render", "frames", out, clock=clock)
    for _ in range(100):
        clock.now += 1.0  # one frame a second: lines at 30, 60, 90 s and at the end
        bar.update(1)
    lines = out.getvalue().splitlines()
    assert [line.split(",")[0] for line in lines] == [
        "render: 30/100 frames (30%)",
        "render: 60/100 frames (60%)",
        "render: 90/100 frames (90%)",
        "render: 100/100 frames (100%)",
    ]
    assert lines[0] == "render: 30/100 frames (30%), elapsed 30s, ETA 1m10s"


def test_unknown_total_has_no_percentage_or_eta():
    clock, out = FakeClock(), io.StringIO()
    bar = LogProgress(0, "decode", "frames", out, per_item=True, clock=clock)
    clock.now += 5
    bar.update(3)
    assert out.getvalue() == "decode: 3/0 frames, elapsed 5s\n"


def test_track_writes_log_lines_to_a_non_terminal_and_a_bar_to_a_terminal():
    clock, out = FakeClock(), io.StringIO()

    def items():
        for i in range(3):
            clock.now += 31.0
            yield i

    assert list(track(items(), 3, "sheet", "sequences", stream=out, clock=clock)) == [0, 1, 2]
    assert out.getvalue().splitlines()[-1] == "sheet: 3/3 sequences (100%), elapsed 1m33s"
    assert "\r" not in out.getvalue()
    tty = Tty()
    assert is_terminal(tty) and not is_terminal(out)
    assert list(track(range(3), 3, "sheet", "sequences", stream=tty)) == [0, 1, 2]
    assert "\r" in tty.getvalue()  # tqdm redraws its bar in place


def test_disabled_progress_prints_nothing():
    out = io.StringIO()
    bar = progress(5, "run", "jobs", stream=out, enabled=False)
    bar.update(5)
    bar.close()
    assert out.getvalue() == ""


def test_durations():
    assert [duration(s) for s in (0, 59.4, 60, 3599, 3600, -2)] == [
        "0s",
        "59s",
        "1m00s",
        "59m59s",
        "1h00m",
        "0s",
    ]


def test_a_heartbeat_line_every_30_s_while_nothing_finishes():
    clock, out = FakeClock(), io.StringIO()
    bar = LogProgress(3, "run", "jobs", out, per_item=True, clock=clock)
    clock.now += 29.0
    bar.beat()  # not due yet
    assert out.getvalue() == ""
    clock.now += 1.0
    bar.beat()
    assert out.getvalue() == "run: 0/3 jobs (0%), elapsed 30s\n"
    clock.now += 10.0
    bar.update(1)  # a finished job writes at once and restarts the 30 s
    clock.now += 20.0
    bar.beat()
    clock.now += 10.0
    bar.beat()
    assert out.getvalue().splitlines()[1:] == [
        "run: 1/3 jobs (33%), elapsed 40s, ETA 1m20s",
        "run: 1/3 jobs (33%), elapsed 1m10s, ETA 2m20s",
    ]


def test_the_heartbeat_thread_stops_on_close():
    bar = LogProgress(1, "run", "jobs", io.StringIO(), per_item=True, heartbeat=True)
    assert bar._thread.is_alive()
    bar.close()
    assert not bar._thread.is_alive()
