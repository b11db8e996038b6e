"""The simulator's fast path flies bit for bit the flights the plain path flew.

The JSBSim model reads and writes its properties through cached property nodes, the loop
skips reads whose values are not used and the recorded rows become columns in one
transposition.  None of that may change a single bit of a flight.  The reference,
``tests/data/jsbsim_fast_path_reference.npz``, was written by this file's ``__main__`` with
the code before those changes (commit 92517d8: ``fdm[name]`` writes, a dict look-up per read,
a per-element NaN conversion), and every recorded column of three short JSBSim flights is
compared with it, exactly (NaN where NaN, the sign of zero included), on the same JSBSim
version (another one may well fly other bits: the test is skipped then):

* ``seed000_sinusoid``, 3 s: JSBSim's own light turbulence, a constant mean wind;
* a 5 s circle in a sheared wind with a gust, a lagged and noisy wind estimate (the wind written
  to JSBSim every FDM step, the total wind read for the estimate).

The laws are part of what is compared: a deliberate change of the 2-D GVF law's numbers
needs the reference written again (below).  The rows-to-columns step is also checked on its
own, against columns built by hand (None as NaN, bools kept).

Only the law's wall-clock cost (``guidance_step_us``) is left out: it is a timing.  To write
the reference again (only on purpose, from code known to be right)::

    python tests/sim/test_jsbsim_fast_path.py
"""

from __future__ import annotations

import sys

import numpy as np
import pytest

from uavguide.mission.loader import load_mission, load_mission_text
from uavguide.sim.runner import SimOptions, fly_mission
from repo_paths import TEST_DATA

REFERENCE = TEST_DATA / "jsbsim_fast_path_reference.npz"

GUSTY = ("name: gusty\nmodel: jsbsim\n"
         "initial_state: {north_m: -100, east_m: 0, altitude_m: 50, heading_deg: 0}\n"
         "wind: {north_m_s: 1, east_m_s: 3, shear: {profile: power, reference_altitude_m: 10, exponent: 0.142857},"
         " gusts: [{start_s: 1, velocity_ned_m_s: [1, 0, -2], rise_s: 1, steady_s: 1, fall_s: 1}],"
         " estimate: {lag_s: 2.0, noise_m_s: 0.2}}\n"
         "path: {type: circle, radius_m: 80, altitude_m: 50}\n"
         "guidance: {k_n: 0.025, k_delta: 1.0}\nsim: {duration_s: 5, seed: 5}\n")

FLIGHTS = {
    "sinusoid": (lambda: load_mission("seed000_sinusoid"), 3.0),
    "gusty": (lambda: load_mission_text(GUSTY, "gusty.yaml"), None),
}
TIMING_FIELDS = ("guidance_step_us",)


def _jsbsim_version() -> str:
    import jsbsim

    return str(jsbsim.__version__)


def _fly(name: str) -> dict[str, np.ndarray]:
    """Every recorded column of one flight on the JSBSim model, keyed run/channel/field."""
    mission, duration_s = FLIGHTS[name]
    res = fly_mission(mission(), SimOptions(model="jsbsim", duration_s=duration_s))
    return {f"{name}/{run.name}/{ch}/{field}": np.asarray(values)
            for run in res.log.runs for ch, cols in run.channels.items()
            for field, values in cols.items() if field not in TIMING_FIELDS}


@pytest.mark.parametrize("name", list(FLIGHTS))
def test_every_column_is_bit_identical_to_the_reference(name):
    ref = np.load(REFERENCE)
    if str(ref["jsbsim_version"]) != _jsbsim_version():
        pytest.skip(f"the reference was flown on JSBSim {ref['jsbsim_version']}, this is {_jsbsim_version()}")
    expected = {k: ref[k] for k in ref.files if k.startswith(f"{name}/")}
    got = _fly(name)
    assert sorted(got) == sorted(expected), "the flight records other channels or fields than the reference"
    assert "state" in {k.split("/")[2] for k in got} and len(got) > 30
    for key, want in expected.items():
        have = got[key]
        assert have.dtype == want.dtype and have.shape == want.shape, (key, have.dtype, have.shape, want.shape)
        if want.dtype.kind == "f":
            # bit for bit: the same 64-bit patterns (NaN where NaN, -0.0 where -0.0)
            same = np.array_equal(have.view(np.int64), want.view(np.int64))
        else:
            same = np.array_equal(have, want)
        assert same, f"{key}: {np.count_nonzero(have != want)} of {have.size} samples differ"


def test_the_reference_is_a_real_flight():
    """Guards the comparison: the reference holds moving, turbulent, gusty flights, so a test
    comparing constants (or empty arrays) could not pass by accident."""
    ref = np.load(REFERENCE)
    runs = {k.split("/")[0] for k in ref.files if "/" in k}
    assert runs == set(FLIGHTS)
    for name in FLIGHTS:
        north, east = (next(ref[k] for k in ref.files if k.startswith(f"{name}/") and k.endswith(f"/state/{axis}_m"))
                       for axis in ("north", "east"))
        travelled_m = np.sum(np.hypot(np.diff(north), np.diff(east)))
        assert len(north) >= 121 and travelled_m > 8.0 * (len(north) - 1) / 60.0    # >= 2 s at 60 Hz, >= 8 m/s
    wind_down = next(ref[k] for k in ref.files if k.startswith("gusty/") and k.endswith("/air/true_wind_down_m_s"))
    assert np.min(wind_down) == pytest.approx(-2.0, abs=1e-6)       # the gust's 2 m/s updraft is in it
    turb = next(ref[k] for k in ref.files if k.startswith("sinusoid/") and k.endswith("/air/true_wind_east_m_s"))
    assert np.std(turb) > 0.05                                       # JSBSim's turbulence is in it


def test_rows_become_columns_with_none_as_nan_and_bools_kept():
    from uavguide.sim.runner import rows_to_columns

    rows = [(0.0, None, True, -0.0), (0.5, 2.5, False, 1e300), (1.0, None, True, float("nan"))]
    cols = rows_to_columns(rows, ("t_s", "maybe", "singular", "x"))       # "singular" is a bool field
    assert cols["t_s"].tolist() == [0.0, 0.5, 1.0] and cols["t_s"].dtype == np.float64
    assert np.isnan(cols["maybe"][[0, 2]]).all() and cols["maybe"][1] == 2.5
    assert cols["singular"].dtype == bool and cols["singular"].tolist() == [True, False, True]
    assert np.signbit(cols["x"][0]) and cols["x"][1] == 1e300 and np.isnan(cols["x"][2])
    empty = rows_to_columns([], ("t_s", "singular"))
    assert empty["t_s"].shape == (0,) and empty["t_s"].dtype == np.float64 and empty["singular"].dtype == bool


if __name__ == "__main__":
    arrays: dict[str, np.ndarray] = {"jsbsim_version": np.array(_jsbsim_version())}
    for flight in FLIGHTS:
        arrays.update(_fly(flight))
    np.savez_compressed(REFERENCE, **arrays)
    print(f"wrote {REFERENCE} ({len(arrays)} columns, {REFERENCE.stat().st_size // 1024} KiB)", file=sys.stderr)
