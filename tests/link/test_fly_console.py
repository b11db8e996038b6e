"""What ``uavguide fly`` says while it flies: the progress line (its cross-track figure
checked against closed forms), the console that keeps it readable, and a real run that
says which vehicle it took and reports about once a second."""

import io
import math
import re
import subprocess
import sys
import time

import pytest

from uavguide.cli.main import _FlyConsole
from uavguide.laws.npfg import path_query_for
from uavguide.link.progress import ProgressLine
from uavguide.metrics import cross_track_m
from uavguide.mission.loader import load_mission
from uavguide.paths.spec import path_from_spec


def _progress(name, **kw):
    m = load_mission(name)
    return ProgressLine(path_query_for(m, next(iter(m.initial_states_map().values()))), **kw)


def test_progress_cross_track_on_a_circle_is_the_distance_to_the_circle():
    pl = _progress("circle_wind")                         # centre (0, 0), radius 80 m
    for n, e in ((85.0, 0.0), (0.0, -60.0), (30.0, 40.0), (300.0, 400.0)):
        assert pl.cross_track_m(0.0, n, e, -50.0) == pytest.approx(abs(math.hypot(n, e) - 80.0), abs=1e-6)


def test_progress_cross_track_on_a_helix_is_the_3d_distance():
    pl = _progress("hgvf_helix_jsbsim")                   # radius 60 m about (0, 0), climbing 5 deg from 40 m
    # on the circle of the start point (angle 180 deg: north -60, east 0) 7 m above the helix start
    d = pl.cross_track_m(0.0, -60.0, 0.0, -47.0)
    assert 0.0 < d <= 7.0 + 1e-6
    # 10 m outside the helix radius at its start height: 10 m (the helix is locally vertical-free)
    assert pl.cross_track_m(0.0, -70.0, 0.0, -40.0) == pytest.approx(10.0, abs=0.05)


def test_progress_cross_track_on_a_moving_curve_agrees_with_the_summarys_metric():
    """The progress figure (the path query, hinted) and summary.json's (metrics.cross_track_m,
    Newton foot points) are computed independently: they agree along a track."""
    m = load_mission("seed000_cassini_moving")
    pl = _progress("seed000_cassini_moving")
    path = path_from_spec(m.path_spec())
    for k in range(12):
        t, n, e = 1.0 * k, -30.0 + 9.0 * k, 20.0 + 4.0 * k
        want = float(cross_track_m(path, t, n, e)[0])
        assert pl.cross_track_m(t, n, e, -50.0) == pytest.approx(want, abs=0.05), (k, want)


def test_progress_is_due_about_once_a_period():
    pl = _progress("circle_wind", period_s=1.0)
    walls = [0.01 * k for k in range(1000)]                 # 10 s at 100 Hz
    assert sum(pl.due(w) for w in walls) == 10


def test_the_line_names_mode_error_failsafe_and_targets():
    pl = _progress("circle_wind")
    line = pl.line(t_s=12.34, duration_s=60, mode="GUIDED", cross_track_m=1.234, failsafe="TELEMETRY_STALE",
                   sent=740, in_control=False)
    assert re.search(r"t +12\.3/60 s +GUIDED +xt +1\.23 m +passive +failsafe TELEMETRY_STALE +sent 740", line)
    assert "xt    -" in pl.line(t_s=0, duration_s=60, mode="FBWA", cross_track_m=math.nan, failsafe=None,
                                sent=0, in_control=False)


class _Tty(io.StringIO):
    def isatty(self):
        return True


def test_on_a_terminal_the_progress_line_is_redrawn_and_cleared_before_a_console_line():
    out, err = io.StringIO(), _Tty()
    c = _FlyConsole(out, err)
    c.progress("one")
    c.progress("two")
    c.say("uavguide fly: an event")
    c.progress("three")
    c.done()
    assert err.getvalue() == "\r\x1b[Kone\r\x1b[Ktwo\r\x1b[K\r\x1b[Kthree\n"
    assert out.getvalue() == "uavguide fly: an event\n"


def test_off_a_terminal_the_progress_is_a_line_every_tenth_report_and_every_one_verbose():
    out, err = io.StringIO(), io.StringIO()
    c = _FlyConsole(out, err)
    for k in range(25):
        c.progress(f"p{k}")
    assert err.getvalue().splitlines() == ["uavguide fly: p0", "uavguide fly: p10", "uavguide fly: p20"]
    err2 = io.StringIO()
    v = _FlyConsole(io.StringIO(), err2, verbose=True)
    for k in range(5):
        v.progress(f"p{k}")
    assert len(err2.getvalue().splitlines()) == 5


@pytest.mark.slow
def test_fly_verbose_says_which_vehicle_it_took_and_reports_each_second(tmp_path):
    t0 = time.monotonic()
    p = subprocess.run([sys.executable, "-m", "uavguide.cli.main", "fly", "circle_wind", "--sitl-model", "reduced",
                        "--duration", "12", "--log", str(tmp_path / "fly"), "-v"],
                       capture_output=True, text=True, timeout=240)
    wall = time.monotonic() - t0
    assert p.returncode == 0, p.stderr[-2000:]
    assert re.search(r"heartbeat from system 1 component 1 \(ARDUPILOTMEGA, FIXED_WING\)", p.stdout)
    assert re.search(r"flying vehicle system 1 component 1: telemetry arriving", p.stdout)
    prog = [ln for ln in p.stderr.splitlines() if re.match(r"uavguide fly: t +[\d.]+/12 s", ln)]
    # about once a second of the flight (12 s of vehicle time at speedup 1), never more often
    assert 9 <= len(prog) <= math.ceil(wall) + 1, (len(prog), wall)
    last = prog[-1]
    assert "GUIDED" in last and "in control" in last and "failsafe none" in last
    xt = float(re.search(r"xt +([\d.]+) m", last).group(1))
    assert 0.0 <= xt < 150.0
