"""``uavguide`` command line: thin wrappers over library functions.

Exit status: 0 success, 1 a flight ended abnormally or could not be flown (``uavguide sim``
reports the cause in one line; a benchmark missing its target is NOT an error, reported
only), 2 bad input (mission file, options, log file), 130 interrupted, 141 the reader of
standard output went away.  An error a command raises is mapped by :func:`exit_code_for`
(one place, used by ``uavguide`` and ``uavguide campaign`` through :func:`run_cli`).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any, TextIO

from uavguide.errors import LinkError, MissionError, SimError, UavguideError
from uavguide.names import MODEL_NAMES, SITL_MODEL_NAMES

if TYPE_CHECKING:
    from uavguide.mission.schema import Mission

EXIT_OK = 0
EXIT_FLIGHT_FAILED = 1        # a runtime failure: the flight, the simulator or the link
EXIT_BAD_INPUT = 2
EXIT_INTERRUPTED = 130        # 128 + SIGINT: Ctrl-C, or SIGTERM (made to interrupt the same way)
EXIT_BROKEN_PIPE = 141        # 128 + SIGPIPE, as a tool killed by a closed pipe


def exit_code_for(exc: UavguideError) -> int:
    """The exit status of an error a command raised (the classes of ``uavguide.errors``):

    * ``SimError``, ``LinkError``: a failure while running -> :data:`EXIT_FLIGHT_FAILED` (1);
    * ``MissionError``, ``PathError``, ``LogError``: bad input -> :data:`EXIT_BAD_INPUT` (2);
    * any other ``UavguideError``: bad input too (2), e.g. a bad option value.
    """
    return EXIT_FLIGHT_FAILED if isinstance(exc, (SimError, LinkError)) else EXIT_BAD_INPUT


def run_cli(command: Callable[[], int]) -> int:
    """Run a command and turn what it raises into one-line messages on stderr and an exit
    status (:func:`exit_code_for`; Ctrl-C 130; a closed stdout 141), never a traceback for
    an error of ours.  A ``MissionError`` prints one line per problem."""
    try:
        return command()
    except MissionError as exc:
        for line in exc.problems:
            print(f"error: {line}", file=sys.stderr)
        print("nothing was flown.", file=sys.stderr)
        return exit_code_for(exc)
    except UavguideError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return exit_code_for(exc)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:
        # the reader went away (`uavguide missions | head`): not an error of ours, and no traceback;
        # stdout is pointed at devnull so that the interpreter's final flush cannot raise again
        try:
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())
        except (OSError, ValueError):
            pass
        return EXIT_BROKEN_PIPE


def _wind(text: str) -> tuple[float, float, float]:
    try:
        parts = [float(p) for p in text.split(",")]
    except ValueError:
        raise argparse.ArgumentTypeError(f"--wind wants N,E,D in m/s, got {text!r}") from None
    if len(parts) == 2:
        parts.append(0.0)
    if len(parts) != 3 or not all(abs(p) < 100 for p in parts):
        raise argparse.ArgumentTypeError(f"--wind wants N,E,D in m/s (each below 100), got {text!r}")
    return tuple(parts)  # type: ignore[return-value]


def _lat_lon_alt(text: str) -> tuple[float, float, float]:
    """LAT,LON,ALT (degrees, degrees, metres above sea level)."""
    parts = text.split(",")
    try:
        lat, lon, alt = (float(p) for p in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected LAT,LON,ALT (degrees, degrees, m MSL), got {text!r}") from None
    if not (abs(lat) <= 89.0 and abs(lon) <= 180.0 and -500.0 <= alt <= 9000.0):
        raise argparse.ArgumentTypeError(f"expected |lat| <= 89, |lon| <= 180, alt in [-500, 9000] m, got {text!r}")
    return lat, lon, alt


def _positive(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not v > 0 or v > 86400:
        raise argparse.ArgumentTypeError(f"expected a number in (0, 86400], got {text!r}")
    return v


def whole_number(option: str, low: int, high: int | None = None) -> Callable[[str], int]:
    """An argparse ``type`` for ``option``: a whole number in [low, high] (no upper end: None),
    else one line saying what it wants and what it got."""
    wants = f"a whole number >= {low}" if high is None else f"a whole number in {low}..{high}"

    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{option} wants {wants}, got {text!r}") from None
        if v < low or (high is not None and v > high):
            raise argparse.ArgumentTypeError(f"{option} wants {wants}, got {text!r}")
        return v

    return parse


_seed = whole_number("--seed", 0)
_helpers = whole_number("--helpers", 0, 64)


def _progress_factory(enabled: bool):
    if not enabled:
        return None
    from tqdm import tqdm

    def factory(run_name: str, total: int):
        bar = tqdm(total=total, desc=f"run {run_name}", unit="step", file=sys.stderr, leave=False,
                   mininterval=0.5)
        last = [0]

        def cb(k: int) -> None:
            bar.update(k - last[0])
            last[0] = k
            if k + (total // 100 or 1) > total:
                bar.close()
        return cb
    return factory


def _print_table(summary: dict[str, Any], file: TextIO | None = None) -> None:
    file = sys.stdout if file is None else file
    head = f"{'run':<10} {'status':<14} {'xt rms':>8} {'xt max':>8} {'steady rms':>10} {'steady max':>10} " \
           f"{'alt rms':>8} {'roll sat':>8} {'rt factor':>9}"
    print(f"mission {summary['mission']}  law {summary['law']}  model {summary['model']}  "
          f"duration {summary['duration_s']} s", file=file)
    print(head, file=file)
    print("-" * len(head), file=file)

    def fmt(v, spec):
        return format(v, spec) if isinstance(v, (int, float)) else "-"

    for name, r in summary["runs"].items():
        print(f"{name:<10} {r['status']:<14} {fmt(r['cross_track_rms_m'], '8.3f')} "
              f"{fmt(r['cross_track_max_m'], '8.2f')} {fmt(r['steady_cross_track_rms_m'], '10.3f')} "
              f"{fmt(r['steady_cross_track_max_m'], '10.3f')} {fmt(r['altitude_rms_m'], '8.3f')} "
              f"{fmt(r['roll_cmd_saturated_fraction'], '8.3f')} {fmt(r['realtime_factor'], '9.0f')}", file=file)
    print("(errors in metres; steady = after "
          f"{summary['steady_after_s']} s; guidance step p50/p99 "
          f"{fmt(summary['guidance_step_us_p50'], '.1f')}/{fmt(summary['guidance_step_us_p99'], '.1f')} us)", file=file)


def _warn_mission(mission: Mission) -> None:
    """Load-time warnings on stderr (they also go to the log and summary.json)."""
    from uavguide.mission.checks import mission_warnings

    for w in mission_warnings(mission):
        print(f"warning: {w.code}: {w.text}", file=sys.stderr)


def _warn_flight(summary: dict) -> None:
    """The warnings a flight earned (after the load-time ones, which were printed already)."""
    from uavguide.summary import RUN_WARNING_CODES

    for w in summary.get("warnings", []):
        if w.get("code") in RUN_WARNING_CODES:
            print(f"warning: {w['code']}: {w['text']}", file=sys.stderr)


def _raise_interrupt(signum: int, frame: Any) -> None:
    raise KeyboardInterrupt


def sigterm_interrupts() -> Any:
    """Make SIGTERM raise KeyboardInterrupt (the simulation loop keeps the flight so far);
    returns the previous handler (for :func:`restore_sigterm`), or None off the main thread
    (signals cannot be set there)."""
    import signal

    try:
        return signal.signal(signal.SIGTERM, _raise_interrupt)
    except ValueError:
        return None


def restore_sigterm(previous: Any) -> None:
    """Put back the SIGTERM handler :func:`sigterm_interrupts` replaced (None: nothing to do)."""
    import signal

    if previous is not None:
        signal.signal(signal.SIGTERM, previous)


def cmd_sim(args) -> int:
    workers = args.helpers if args.helpers is not None else (2 if (os.cpu_count() or 1) > 1 else 0)
    if workers <= 0:
        return _sim(args, None)
    from uavguide.plot_pool import PlotPool

    # forked first, before any thread exists and before the mission is read: the renderers
    # import matplotlib while this process imports the rest and flies, then draw the figures
    # beside the summary (uavguide/plot_pool.py); the live log's writer process is forked in
    # _sim (uavguide/log/live_process.py)
    with PlotPool(workers) as pool:
        return _sim(args, pool)


def _sim(args, pool) -> int:
    from uavguide.mission.loader import load_mission

    mission = load_mission(args.mission)
    _warn_mission(mission)
    out = Path(args.out) if args.out else Path("runs") / mission.name
    out.mkdir(parents=True, exist_ok=True)
    if pool is not None:
        from uavguide.metrics import cross_track_is_closed_form

        if not cross_track_is_closed_form(mission.path_spec()):
            # the numeric cross-track method's KD-tree, imported by one renderer while the
            # aircraft flies; that renderer measures the flight (uavguide/outputs.py)
            pool.submit("prepare_cross_track", pin=0)
    from uavguide.log.mcap_log import LiveFlightLog
    from uavguide.sim.runner import SimOptions

    opts = SimOptions(model=args.model, duration_s=args.duration, wind_ned_m_s=args.wind, seed=args.seed,
                      turbulence=args.turbulence)
    show = args.progress if args.progress is not None else sys.stderr.isatty()
    # the flight is streamed to flight.mcap as it flies (flushed twice a second), so that a
    # kill -9 or a power loss leaves a log that read_flight_log(recover=True) and plot read;
    # a failing disk is said once and the flight goes on
    # (written by a forked process beside the flight where the machine has more than one core:
    # uavguide/log/live_process.py; the same file)
    def log_failed(reason: str) -> None:
        print(f"LOG_FAILED: {reason}; flying on without the live log", file=sys.stderr)

    if pool is not None:
        from uavguide.log.live_process import ForkedLiveLog

        live = ForkedLiveLog.create(out / "flight.mcap", on_failure=log_failed)
    else:
        live = LiveFlightLog(out / "flight.mcap", on_failure=log_failed)
    try:
        return _fly_and_write(args, mission, out, pool, live, opts, show)
    finally:
        end = getattr(live, "end", None)     # the writer process: waited for and reaped, however
        if end is not None:                  # this ends (a failed flight, bad input, Ctrl-C)
            end()


def _fly_and_write(args, mission, out: Path, pool, live, opts, show) -> int:
    from uavguide.log.mcap_log import replace_flight_log
    from uavguide.outputs import write_flight_outputs
    from uavguide.sim.runner import fly_mission

    previous = sigterm_interrupts()      # SIGTERM stops the flight like Ctrl-C: status "stopped"
    try:
        result = fly_mission(mission, opts, progress_factory=_progress_factory(show), log_sink=live)
    except MissionError:
        raise                     # bad input found by the runner: exit 2, as at load time
    except (UavguideError, ArithmeticError, ValueError) as exc:
        # the mission was valid but could not be flown (a law failing on a state, the JSBSim
        # trim failing, numbers overflowing): a flight failure, one line, no traceback
        cause = " ".join(str(exc).split()) or type(exc).__name__
        if not isinstance(exc, UavguideError):
            cause = f"{type(exc).__name__}: {cause}"
        if len(cause) > 300:
            cause = cause[:297] + "..."
        print(f"error: mission {mission.name}: flight failed: {cause}", file=sys.stderr)
        return EXIT_FLIGHT_FAILED
    finally:
        restore_sigterm(previous)
        live.close()             # a failed flight keeps its live log: a cut log, status log_cut
    if any(r.status == "stopped" for r in result.log.runs):
        print("stopped: the flight was interrupted; writing what was flown", file=sys.stderr)
    def complete_log(log, summary):
        log.meta["warnings"] = summary["warnings"]      # every warning is in the log too
        _warn_flight(summary)
        # the live log becomes the complete log in place: the final meta, the index and the
        # footer appended.  Only a live log that failed, or that an interrupt caught inside a
        # write, is written again whole (in one step: never a moment without a log)
        if not live.finish(log):
            replace_flight_log(log, out / "flight.mcap", live)

    summary, written = write_flight_outputs(result, out, extra={"mission_file": str(args.mission)},
                                            before_plots=complete_log, pool=pool)
    _print_table(summary)
    print("wrote " + ", ".join(str(p) for p in [out / "flight.mcap", *written]))
    return EXIT_OK if summary["status"] in ("completed", "path_complete") else EXIT_FLIGHT_FAILED


def cmd_plot(args) -> int:
    from uavguide.log.mcap_log import read_flight_log
    from uavguide.plots import plot_all
    from uavguide.replay.detect import detect_format

    fmt = detect_format(args.log)
    if fmt != "mcap":                  # a tlog, DataFlash or ULog: the recorded flight about a mission's path
        from uavguide.mission.loader import load_mission
        from uavguide.replay import read_flight
        from uavguide.replay.run import flight_log_of

        if not args.mission:
            raise UavguideError(f"{args.log}: a {fmt} file holds no uavguide path: give --mission M to draw it against")
        flight = read_flight(args.log)
        print(flight.describe(), file=sys.stderr)
        log = flight_log_of(flight, load_mission(args.mission))
    else:
        log = read_flight_log(args.log, recover=True)     # a log cut by kill -9 still plots
    rec = log.meta.get("recovered")
    if rec:
        from uavguide.log.mcap_log import Recovery

        print(f"warning: log_cut: {args.log}: {Recovery(**rec)}", file=sys.stderr)
    out = Path(args.out) if args.out else Path(args.log).resolve().parent
    out.mkdir(parents=True, exist_ok=True)
    for p in plot_all(log, out):
        print(f"wrote {p}")
    return EXIT_OK


def cmd_missions(args) -> int:
    from uavguide.mission.loader import list_shipped_missions, load_mission

    for name in list_shipped_missions():
        m = load_mission(name)
        desc = " ".join((m.description or "").split())
        first = desc
        if len(first) > 90:
            first = first[:87] + "..."
        print(f"{name:<24} {m.model:<9} {m.path_spec()['type']:<11} {first}")
    return EXIT_OK


def cmd_laws(args) -> int:
    """Every law of the registry: the paths it flies and its gains with their defaults."""
    from uavguide.laws import LAWS
    from uavguide.laws.base import LawConfig

    shared = set(LawConfig.model_fields)
    for name, cfg in LAWS.items():
        print(f"{name}: {cfg.summary}")
        print(f"  flies: {', '.join(cfg.path_types)}")
        gains = []
        for key, field in cfg.model_fields.items():
            if key in shared:
                continue
            default = field.default
            gains.append(f"{key} = {'(filled in for the mission)' if default is None else default}")
        print(f"  gains: {'; '.join(gains) if gains else '(none of its own)'}")
    print("every law also takes: " + ", ".join(k for k in LawConfig.model_fields if k != "law"))
    return EXIT_OK


def _end_progress(kwargs) -> None:
    screen = getattr(kwargs.get("progress"), "__self__", None)
    if screen is not None:
        screen.done()


class _FlyConsole:
    """Console lines and the progress line of ``fly``.  On a terminal the progress line is
    redrawn in place (console lines clear it first); elsewhere it is a plain line every
    ``PLAIN_EVERY`` reports (every report with ``-v``)."""

    PLAIN_EVERY = 10

    def __init__(self, out, err, verbose: bool = False):
        self.out, self.err = out, err
        self.tty = bool(getattr(err, "isatty", lambda: False)()) and not verbose
        self.verbose = verbose
        self._shown = False
        self._n = 0

    def _clear(self) -> None:
        if self._shown:
            self.err.write("\r\033[K")
            self.err.flush()
            self._shown = False

    def say(self, line: str) -> None:
        self._clear()
        print(line, file=self.out, flush=True)

    def progress(self, line: str) -> None:
        self._n += 1
        if self.tty:
            self.err.write("\r\033[K" + line)
            self.err.flush()
            self._shown = True
        elif self.verbose or self._n % self.PLAIN_EVERY == 1:
            print(f"uavguide fly: {line}", file=self.err, flush=True)

    def done(self) -> None:
        if self._shown:
            self.err.write("\n")
            self.err.flush()
            self._shown = False


def cmd_fly(args) -> int:
    from uavguide.link.connection import load_signing_key
    from uavguide.flight import fly
    from uavguide.link.companion import NoVehicleError, lead_setting
    from uavguide.link.supervisor import STATUS_EXIT
    from uavguide.mission.loader import load_mission

    key = load_signing_key(args.signing_key) if args.signing_key else None
    if args.baud <= 0:
        raise UavguideError(f"--baud must be a positive baud rate, got {args.baud}")
    if args.vehicle_mission:
        if args.mission is not None:
            raise UavguideError("give a MISSION or --vehicle-mission, not both")
        if args.connect is None:
            raise UavguideError("--vehicle-mission needs --connect: the built-in SITL starts with no mission "
                                "(run 'uavguide sitl' and upload one, e.g. with MAVProxy's 'wp load')")
        from uavguide.flight import mission_from_vehicle
        from uavguide.link.vehicle_mission import VehicleMissionError

        try:
            mission = mission_from_vehicle(
                args.connect, profile=args.profile, baud=args.baud, signing_key=key,
                target_system=args.target_system, target_component=args.target_component,
                heartbeat_timeout_s=args.heartbeat_timeout or 30.0,
                console=None if args.quiet else (lambda line: print(line, file=sys.stderr if args.json else
                                                                    sys.stdout, flush=True)))
        except (VehicleMissionError, MissionError) as exc:   # no vehicle, or no flyable mission on it: not bad input
            print(f"error: {' '.join(str(exc).split())}", file=sys.stderr)
            print("status no_vehicle_mission: nothing was flown", file=sys.stderr)
            return EXIT_FLIGHT_FAILED
    elif args.mission is None:
        raise UavguideError("fly needs a MISSION (a YAML file or a shipped mission's name) or --vehicle-mission")
    else:
        mission = load_mission(args.mission)
    _warn_mission(mission)
    out = Path(args.log) if args.log else Path("runs") / f"{mission.name}-fly"
    kwargs: dict[str, Any] = {}
    if args.pitch_offset_deg is not None:
        kwargs["pitch_offset_rad"] = math.radians(args.pitch_offset_deg)
    for name, value, hi in (("--target-system", args.target_system, 255),
                            ("--target-component", args.target_component, 255)):
        if value is not None and not 1 <= value <= hi:
            raise UavguideError(f"{name} must be 1..{hi}, got {value}")
    kwargs["lead"] = lead_setting(args.lead)     # a bad value is bad input (exit 2) before anything starts
    kwargs["home"] = args.home
    kwargs["heartbeat_timeout_s"] = args.heartbeat_timeout
    kwargs["baud"] = args.baud
    if args.quiet:
        kwargs["console"] = None
    else:
        screen = _FlyConsole(sys.stderr if args.json else sys.stdout, sys.stderr, verbose=args.verbose)
        kwargs["console"], kwargs["progress"], kwargs["verbose"] = screen.say, screen.progress, args.verbose
    report = sys.stderr if args.json else sys.stdout      # where the table and status line go
    kwargs["home_limit_m"] = args.home_limit
    if args.sitl_home is not None:
        if args.connect is not None:
            raise UavguideError("--sitl-home works only with the built-in SITL (no --connect)")
        kwargs["sitl_home"] = args.sitl_home
    if args.sitl_fault:
        if args.connect is not None:
            raise UavguideError("--sitl-fault works only with the built-in SITL (no --connect)")
        from uavguide.sitl.faults import parse_faults

        parse_faults(args.sitl_fault)        # a bad spec is bad input (exit 2) before anything starts
        kwargs["sitl_faults"] = tuple(args.sitl_fault)
    try:
        summary = fly(mission, connect=args.connect, profile=args.profile, log_dir=out,
                      take_control=args.take_control or args.connect is None, duration_s=args.duration,
                      signing_key=key, speedup=args.speedup, sitl_model=args.sitl_model,
                      target_system=args.target_system, target_component=args.target_component, **kwargs)
    except NoVehicleError as exc:
        _end_progress(kwargs)           # nothing answered: not bad input, a flight that never began
        print(f"error: {exc}", file=sys.stderr)
        print("status no_vehicle: nothing was flown", file=sys.stderr)
        return STATUS_EXIT["no_vehicle"]
    _end_progress(kwargs)
    if summary is None:
        return EXIT_FLIGHT_FAILED
    if args.json:
        print(json.dumps(summary, indent=1, default=str), flush=True)
    if summary.get("flown") is False:
        print(f"status {summary.get('status')}: nothing was flown ({summary.get('reason')}); wrote {out}",
              file=sys.stderr)
        return _status_exit(summary.get("status"))
    if "runs" in summary and not args.quiet:
        _print_table(summary, file=report)
    status = summary.get("status")
    link = summary.get("link") or {}
    if status == "link_lost":
        print(f"link lost at mission time {link.get('link_lost_at_s', ['?'])[-1]} s", file=sys.stderr)
    print(f"status {status}; wrote {out}", file=report)
    return _status_exit(status)


def _status_exit(status: Any) -> int:
    """The exit status of ``uavguide fly`` for a flight's summary status (1 for one it does not know)."""
    from uavguide.link.supervisor import STATUS_EXIT

    return STATUS_EXIT.get(status, EXIT_FLIGHT_FAILED) if isinstance(status, str) else EXIT_FLIGHT_FAILED


def cmd_sitl(args) -> int:
    from uavguide.sitl.server import run_sitl

    return run_sitl(args.mission, model=args.model, listen=args.listen, speedup=args.speedup,
                    autopilot=args.autopilot, duration_s=args.duration, signing_key_file=args.signing_key,
                    initial_mode=args.mode, faults=args.fault or (), home=args.home)


def cmd_bench_link(args) -> int:
    from uavguide.bench import bench_link

    return bench_link(seconds=args.seconds, model=args.model)


def cmd_bench_step(args) -> int:
    from uavguide.bench import bench_steps

    return bench_steps(samples=args.samples, sim_seconds=args.sim_seconds)


def cmd_mission_import(args) -> int:
    """``uavguide mission import FILE --out MISSION.yaml``: a .plan, WPL, GeoJSON or KML file as a mission."""
    from uavguide.mission.interchange import import_mission

    src, out = Path(args.file), Path(args.out)
    try:
        if out.exists() and src.exists() and out.resolve() == src.resolve():
            raise UavguideError(f"--out {args.out} is the file being imported: give another name")
        extra = {"altitude_m": args.altitude} if args.altitude is not None else {}
        result = import_mission(src, fmt=args.format, home=args.home, name=args.name or out.stem, **extra)
    except MissionError as exc:
        for line in exc.problems:
            print(f"error: {line}", file=sys.stderr)
        print("nothing was written.", file=sys.stderr)
        return EXIT_BAD_INPUT
    print(result.summary())
    for line in result.unsupported:
        print(f"not imported: {line}")
    for line in result.notes:
        print(f"note: {line}")
    try:
        out.write_text(result.to_yaml(), encoding="utf-8")
    except OSError as exc:
        raise UavguideError(f"cannot write {args.out}: {exc.strerror or exc}") from None
    print(f"wrote {out}")
    return EXIT_OK


def cmd_mission_export(args) -> int:
    """``uavguide mission export MISSION --format plan|geojson|kml [--out FILE]``."""
    from uavguide.mission.interchange import export_mission
    from uavguide.mission.loader import load_mission

    mission = load_mission(args.mission)
    text, notes = export_mission(mission, args.format)
    for line in notes:
        print(f"note: {line}", file=sys.stderr)
    if args.out:
        try:
            Path(args.out).write_text(text, encoding="utf-8")
        except OSError as exc:
            raise UavguideError(f"cannot write {args.out}: {exc.strerror or exc}") from None
        print(f"wrote {args.out}", file=sys.stderr)
    else:
        sys.stdout.write(text)
    return EXIT_OK


def _gain(text: str) -> tuple[str, object]:
    """``--gain k=v``: a gain of the law (a number when it reads as one)."""
    key, sep, value = text.partition("=")
    if not sep or not key.strip():
        raise argparse.ArgumentTypeError(f"expected NAME=VALUE, got {text!r}")
    try:
        v: object = float(value)
    except ValueError:
        v = value.strip()
    return key.strip(), v


def cmd_replay(args) -> int:
    """``uavguide replay LOG``: see uavguide/replay/run.py."""
    from uavguide.mission.loader import load_mission
    from uavguide.replay import read_flight
    from uavguide.replay.detect import detect_format
    from uavguide.replay.run import refly, replay_open_loop, replay_uavguide_log, write_replay_outputs

    gains = dict(args.gain or [])
    mission = load_mission(args.mission) if args.mission else None
    fmt = detect_format(args.log)
    out = Path(args.out) if args.out else Path(args.log).resolve().parent / "replay"
    if fmt == "mcap" and not args.open_loop:
        result, mission = replay_uavguide_log(args.log, run=args.run, mission=mission, law=args.law, gains=gains,
                                              t_from_s=args.from_s, t_to_s=args.to_s)
    else:
        flight = read_flight(args.log, run=args.run)
        print(flight.describe(), file=sys.stderr)
        for g in flight.gaps:
            print(f"note: {args.log}: no position from {g.start_s:.1f} s for {g.duration_s:.1f} s", file=sys.stderr)
        if mission is None:
            if fmt != "mcap":
                raise UavguideError(f"{args.log}: a {fmt} log holds no uavguide mission: give --mission M "
                                    f"(the path is placed at the log's origin)")
            from uavguide.log.mcap_log import read_flight_log
            from uavguide.mission.loader import mission_from_data

            mission = mission_from_data(read_flight_log(args.log, recover=True).meta["mission_spec"], args.log)
        result, mission = replay_open_loop(flight, mission, law=args.law, gains=gains, t_from_s=args.from_s,
                                           t_to_s=args.to_s, pitch_offset_rad=math.radians(args.pitch_offset_deg),
                                           lead_s=args.lead)
    extra = {}
    if args.refly:
        flown, wind = refly(result, mission, model=args.model, source=str(args.log))
        from uavguide.outputs import write_flight_outputs

        s, _ = write_flight_outputs(flown, out / "refly")
        extra = {"refly": {"model": args.model, "wind_ned_m_s": list(wind), "status": s["status"],
                           "steady_cross_track_rms_m": s.get("steady_cross_track_rms_m"),
                           "cross_track_rms_m": s.get("runs", {}).get("main", {}).get("cross_track_rms_m")}}
    summary, written = write_replay_outputs(result, mission, out, source={"log": str(args.log), "format": fmt},
                                            extra=extra)
    for line in result.notes:
        print(f"note: {line}", file=sys.stderr)

    def deg(key):
        v = summary.get(key)
        return "-" if v is None else f"{math.degrees(v):.4g} deg"

    print(f"{summary['kind']} replay of {args.log} with law {summary['law']}: {summary['cycles']} cycles "
          f"({summary['t_from_s']:.1f}-{summary['t_to_s']:.1f} s) at {summary['realtime_factor']:.0f}x real time")
    print(f"  command differences (replayed - recorded): roll RMS {deg('roll_cmd_diff_rms_rad')}, max "
          f"{deg('roll_cmd_diff_max_rad')}; pitch max {deg('pitch_cmd_diff_max_rad')}; flight path max "
          f"{deg('flight_path_cmd_diff_max_rad')}{'  (exact)' if summary['exact'] else ''}")
    rs = summary.get("recorded_steady_cross_track_rms_m")
    line = f"  recorded steady cross-track RMS {rs:.3f} m" if rs is not None else "  recorded cross-track: -"
    if args.refly:
        r2 = extra["refly"]["steady_cross_track_rms_m"]
        line += f"; re-flown ({args.model}, {extra['refly']['status']}) {r2:.3f} m" if r2 is not None else ""
    print(line)
    print("wrote " + ", ".join(str(p) for p in written))
    return EXIT_OK


def _add_mission_commands(sub) -> None:
    """The ``mission`` group: ``import`` and ``export`` (uavguide/mission/interchange.py)."""
    mi = sub.add_parser("mission", help="import a mission from, or export one to, QGroundControl, MAVLink WPL, "
                                        "GeoJSON or KML files")
    msub = mi.add_subparsers(dest="mission_command", required=True)
    im = msub.add_parser("import", help="a .plan, QGC WPL 110, GeoJSON or KML file as a uavguide mission",
                         description="Read FILE and write a mission YAML: navigation waypoints and loiters become "
                                     "one waypoints path flown by law hgvf; what is not imported is listed.")
    im.add_argument("file", help="a QGroundControl .plan, a QGC WPL 110 file (.waypoints), a .geojson or a .kml")
    im.add_argument("--out", required=True, help="the mission YAML to write")
    im.add_argument("--format", choices=["plan", "wpl", "geojson", "kml"],
                    help="the file's format (default: from the suffix, else the content)")
    im.add_argument("--home", type=_lat_lon_alt, metavar="LAT,LON,ALT",
                    help="the mission's home, ALT m MSL (default: the file's planned home; GeoJSON/KML: the "
                         "home point, else the first point)")
    im.add_argument("--name", help="the mission's name (default: the output file's stem)")
    im.add_argument("--altitude", type=float, metavar="M",
                    help="height above home of points without an altitude (GeoJSON, KML clampToGround; default 50)")
    im.set_defaults(func=cmd_mission_import)
    ex = msub.add_parser("export", help="write a mission's path as a .plan, GeoJSON or KML file",
                         description="Write MISSION's path (its waypoints, or the curve sampled) with its home, for "
                                     "viewing in QGroundControl or a GIS.")
    ex.add_argument("mission", help="mission YAML file, or the name of a shipped mission")
    ex.add_argument("--format", choices=["plan", "geojson", "kml"], required=True, help="the file format")
    ex.add_argument("--out", help="the file to write (default: standard output)")
    ex.set_defaults(func=cmd_mission_export)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="uavguide", description="Guiding-vector-field guidance for fixed-wing UAVs.")
    from uavguide import __version__
    p.add_argument("--version", action="version", version=f"uavguide {__version__}")
    sub = p.add_subparsers(dest="command", required=True)

    s = sub.add_parser("sim", help="fly a mission against a simulated aircraft",
                       description="Fly MISSION (a file path or a shipped mission name) and write "
                                   "flight.mcap, summary.json and the plots (track.png, errors.png, "
                                   "attitude.png, wind.png; track3d.png for 3-D paths) to --out.")
    s.add_argument("mission", help="mission YAML file, or the name of a shipped mission (see 'uavguide missions')")
    s.add_argument("--out", help="output folder for flight.mcap, summary.json and the plots "
                                 "(default runs/<mission name>)")
    s.add_argument("--model", choices=list(MODEL_NAMES),
                   help="aircraft model (default: the mission's; missions default to jsbsim)")
    s.add_argument("--turbulence", choices=["none", "light", "moderate", "severe"],
                   help="MIL-F-8785C turbulence intensity, on every model (default: the mission's)")
    s.add_argument("--duration", type=_positive, help="flight time in seconds (default: the mission's)")
    s.add_argument("--wind", type=_wind, help="mean wind N,E[,D] in m/s (default: the mission's)")
    s.add_argument("--seed", type=_seed, help="random seed for measurement noise (default: the mission's)")
    s.add_argument("--progress", dest="progress", action="store_true", default=None,
                   help="show a progress bar (default: when stderr is a terminal)")
    s.add_argument("--no-progress", dest="progress", action="store_false")
    s.add_argument("--helpers", type=_helpers, default=None, metavar="N",
                   help="helper processes beside the flight: N plot renderers (they import matplotlib while "
                        "it flies) and a process that writes the live log (default 2 on a multi-core machine; "
                        "0: the log and the plots are written by this process alone). The files are the same")
    s.set_defaults(func=cmd_sim)

    pl = sub.add_parser("plot", help="redraw a flight's plots (track.png, errors.png, attitude.png, wind.png; "
                                     "track3d.png for 3-D paths) from its log alone",
                        description="Draw the plots of LOG into --out: track.png, errors.png and attitude.png; "
                                    "wind.png when the log holds the air data (a simulated flight's); track3d.png "
                                    "for 3-D paths. Only the plots are written (no log, no summary.json).")
    pl.add_argument("log", help="a flight.mcap written by uavguide, or a .tlog, DataFlash .bin or PX4 .ulg")
    pl.add_argument("--mission", help="logs from other tools: the mission whose path to draw the flight against "
                                      "(placed at the log's origin)")
    pl.add_argument("--out", help="output folder (default: beside the log)")
    pl.set_defaults(func=cmd_plot)

    f = sub.add_parser("fly", help="fly a mission through a flight controller over MAVLink (the companion daemon)",
                       description="Fly MISSION through a flight controller over MAVLink. With no --connect, "
                                   "starts the built-in SITL vehicle on loopback and flies against it.")
    f.add_argument("mission", nargs="?", help="mission YAML file, or the name of a shipped mission (none with "
                                              "--vehicle-mission)")
    f.add_argument("--vehicle-mission", action="store_true",
                   help="fly the mission the vehicle holds (planned in QGroundControl, uploaded as usual): it is "
                        "downloaded with the MAVLink mission protocol and flown by HGVF about the vehicle's home; "
                        "needs --connect")
    f.add_argument("--connect", help="the vehicle's link: a serial device (/dev/ttyAMA0 or /dev/serial0 on a "
                                     "Raspberry Pi's UART, /dev/ttyACM0 or /dev/ttyUSB0 over USB, with --baud), "
                                     "udpin:0.0.0.0:14550 (listen), udpout:HOST:PORT, or tcp:HOST:PORT "
                                     "(default: the built-in SITL)")
    f.add_argument("--baud", type=int, default=57600, metavar="RATE",
                   help="serial links only: the baud rate (default 57600, the autopilots' telemetry-port "
                        "default; USB links ignore it)")
    f.add_argument("--profile", choices=["ardupilot", "px4"], default="ardupilot",
                   help="flight controller: ardupilot (GUIDED) or px4 (OFFBOARD); default ardupilot")
    f.add_argument("--log", help="output folder (default runs/<mission name>-fly)")
    f.add_argument("--take-control", action="store_true",
                   help="switch the vehicle into the guided mode ourselves (always on with the built-in SITL)")
    f.add_argument("--duration", type=_positive, help="flight time in seconds (default: the mission's)")
    f.add_argument("--signing-key", help="MAVLink 2 signing key file (a passphrase, or 64 hex digits)")
    f.add_argument("--speedup", type=_positive, help="built-in SITL only: run the vehicle N times faster")
    f.add_argument("--sitl-model", choices=list(SITL_MODEL_NAMES), default="jsbsim",
                   help="built-in SITL only: the aircraft model (default jsbsim)")
    f.add_argument("--sitl-fault", action="append", default=[], metavar="SPEC",
                   help="built-in SITL only: inject a fault (repeatable; the language of 'uavguide sitl --fault')")
    f.add_argument("--target-system", type=int, metavar="ID",
                   help="the vehicle's MAVLink system id (default: the first autopilot that heartbeats and answers)")
    f.add_argument("--target-component", type=int, default=1, metavar="ID",
                   help="the autopilot component that speaks for the vehicle (default 1)")
    f.add_argument("--lead", default="auto", metavar="auto|off|SECONDS",
                   help="predict each cycle's state this far ahead, for the link's delay: auto (default) "
                        "is the round trip TIMESYNC measures; at most 0.5 s")
    f.add_argument("--home", choices=["mission", "vehicle"], default=None,
                   help="mission: fly the path where the mission's home says, and refuse "
                        "(HOME_MISMATCH) when the vehicle's home is farther than --home-limit from it; "
                        "vehicle: lay the path around the vehicle's own home (for shapes, not places); "
                        "default: the mission's 'home' (vehicle when it says 'home: vehicle', else mission)")
    f.add_argument("--home-limit", type=_positive, metavar="M",
                   help="with --home mission: the farthest the vehicle's home may be from the mission's "
                        "(default: the geofence radius, 1000 m)")
    f.add_argument("--json", action="store_true",
                   help="print summary.json to stdout at the end (console lines go to stderr), for scripts")
    f.add_argument("-q", "--quiet", action="store_true",
                   help="no console lines, no progress and no table; errors and the last status line only")
    f.add_argument("-v", "--verbose", action="store_true",
                   help="every event on the console (streams, home, vehicle), and the progress line as a new "
                        "line every second")
    f.add_argument("--heartbeat-timeout", type=_positive, metavar="S",
                   help="give up when no vehicle heartbeats and answers within S seconds: exit 1 "
                        "(default 30; 60 with the built-in SITL)")
    f.add_argument("--sitl-home", type=_lat_lon_alt, metavar="LAT,LON,ALT",
                   help="built-in SITL only: where the vehicle's home is (default: the mission's)")
    f.add_argument("--pitch-offset-deg", type=float,
                   help="trim angle of attack added to the flight-path command (default 2.25, the "
                        "Paparazzi-class airframe)")
    f.set_defaults(func=cmd_fly)

    v = sub.add_parser("sitl", help="a simulated vehicle that speaks MAVLink like ArduPlane (or PX4)")
    v.add_argument("--mission", default="seed000_sinusoid",
                   help="mission whose initial state, wind and airframe the vehicle starts from "
                        "(default seed000_sinusoid)")
    v.add_argument("--model", choices=list(SITL_MODEL_NAMES), default="jsbsim", help="aircraft model")
    v.add_argument("--listen", default="udpin:127.0.0.1:14550", help="pymavlink URL to serve on")
    v.add_argument("--speedup", type=_positive, default=1.0, help="physics N times faster than the wall clock")
    v.add_argument("--autopilot", choices=["ardupilot", "px4"], default="ardupilot",
                   help="whose semantics to play (default ardupilot)")
    v.add_argument("--mode", default="LOITER", help="initial flight mode (default LOITER)")
    v.add_argument("--duration", type=_positive, help="stop after this many seconds of vehicle time")
    v.add_argument("--signing-key", help="MAVLink 2 signing key file")
    v.add_argument("--home", type=_lat_lon_alt, metavar="LAT,LON,ALT",
                   help="the vehicle's home (HOME_POSITION, its local origin; default: the mission's)")
    v.add_argument("--fault", action="append", metavar="SPEC",
                   help="inject a fault, KIND[:ARGS][@START[+DURATION]] in vehicle seconds (repeatable), "
                        "e.g. --fault loss:20%%@30+10 --fault latency:150ms,jitter=50@0; "
                        "kinds and keys: uavguide/sitl/faults.py")
    v.set_defaults(func=cmd_sitl)

    _add_mission_commands(sub)
    from uavguide.cli.campaign import add_parser as _add_campaign

    _add_campaign(sub)
    rp = sub.add_parser("replay", help="run a recorded flight (uavguide MCAP, .tlog, .bin, .ulg) again through a law",
                        description="Replay LOG: its recorded states through the mission's law (a uavguide log "
                                    "with its own law and gains reproduces its commands exactly), compare the "
                                    "commands, and with --refly fly the mission closed loop from the recorded start.")
    rp.add_argument("log", help="a uavguide flight.mcap, a MAVLink .tlog, an ArduPilot .bin or a PX4 .ulg")
    rp.add_argument("--mission", help="the mission whose path and law to replay against (default: the log's own; "
                                      "required for logs from other tools)")
    rp.add_argument("--law", help="replay with this law instead (uavguide laws lists them)")
    rp.add_argument("--gain", action="append", type=_gain, metavar="NAME=VALUE", help="a gain of the law (repeatable)")
    rp.add_argument("--from", dest="from_s", type=float, metavar="S", help="replay from this log time (s)")
    rp.add_argument("--to", dest="to_s", type=float, metavar="S", help="replay up to this log time (s)")
    rp.add_argument("--run", help="the run of a multi-run log (default: the first)")
    rp.add_argument("--out", help="output folder (default: replay/ beside the log)")
    rp.add_argument("--open-loop", action="store_true",
                    help="interpolate the recorded states at the law's own rate even for a uavguide log")
    rp.add_argument("--pitch-offset-deg", type=float, default=0.0,
                    help="trim angle of attack the law adds to its flight-path command (logs from other tools)")
    rp.add_argument("--lead", type=float, default=0.0, metavar="S",
                    help="open loop: predict each state S seconds ahead as the daemon does for its link "
                         "(uavguide fly's summary.json link.lead_s); default 0")
    rp.add_argument("--refly", action="store_true",
                    help="also fly the mission in the simulator from the recorded start, in the log's wind")
    rp.add_argument("--model", choices=list(SITL_MODEL_NAMES), default="reduced",
                    help="the model --refly flies (one that flies attitude commands)")
    rp.set_defaults(func=cmd_replay)

    m = sub.add_parser("missions", help="list the shipped missions")
    m.set_defaults(func=cmd_missions)

    lw = sub.add_parser("laws", help="list the guidance laws, the paths each flies and its gains")
    lw.set_defaults(func=cmd_laws)

    b = sub.add_parser("bench-step", help="benchmark the guidance step per path type and the sim real-time factor")
    b.add_argument("--samples", type=int, default=20000, help="guidance steps timed per path type")
    b.add_argument("--sim-seconds", type=float, default=300.0, help="simulated seconds for the real-time factor")
    b.set_defaults(func=cmd_bench_step)

    bl = sub.add_parser("bench-link", help="benchmark the daemon's latency and loop jitter against the SITL vehicle")
    bl.add_argument("--seconds", type=_positive, default=30.0, help="flight time (real time), default 30")
    bl.add_argument("--model", choices=list(SITL_MODEL_NAMES), default="jsbsim", help="the SITL's model")
    bl.set_defaults(func=cmd_bench_link)
    return p


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    func: Callable[[argparse.Namespace], int] = args.func
    return run_cli(lambda: func(args))


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
