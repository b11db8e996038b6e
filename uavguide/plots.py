"""Static plots of a flight: the top-view track and the error time histories.

Conventions: the top view puts East (m) on the horizontal axis and North (m) on
the vertical axis with equal aspect, i.e. a map seen from above with North up.
Angles are stored in radians and shown in degrees where labelled so.

matplotlib is imported and the non-interactive Agg backend selected only when a
plot function is called, never at import of uavguide.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Callable, cast

import numpy as np

from uavguide.log.record import FlightLog

QUIVER_N = 15            # arrows per side of the guiding-field quiver
MARGIN_FRACTION = 0.12   # empty border around the data in the track plot
DPI = 120


def _pyplot():
    """pyplot with the Agg backend (selected here, at call time)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def _save(fig, out_png) -> None:
    """Lay the figure out (``tight_layout``) and write it as a PNG at ``DPI``.

    The pixels are matplotlib's own (Agg renders them, through ``savefig``); two costs are
    cut around them.  ``tight_layout`` leaves a placeholder layout engine on the figure, and
    ``savefig`` draws a figure that has one twice (first with rendering disabled, for layouts
    computed at draw time): with no engine left it draws once.  And the PNG is encoded here
    (:func:`_png_bytes`) instead of by Pillow, whose adaptive row filters made the encoding
    the largest single cost of the plots (about 0.3 s for a 1080 x 1368 figure, against
    0.07 s here; flat-coloured plots compress as well unfiltered: the files come out up to
    20 % smaller, or up to 15 % larger for a nearly empty figure)."""
    import io

    import matplotlib

    fig.tight_layout()
    if not (matplotlib.rcParams["figure.autolayout"] or matplotlib.rcParams["figure.constrained_layout.use"]):
        fig.set_layout_engine(None)    # None (not the placeholder): savefig's pre-draw is skipped
    buf = io.BytesIO()
    fig.savefig(buf, format="rgba", dpi=DPI)          # Agg's RGBA buffer, row by row from the top
    raw = buf.getbuffer()
    # Agg sizes its canvas as int(size in inches x dpi); anything else: matplotlib writes it
    width, height = int(fig.get_figwidth() * DPI), int(fig.get_figheight() * DPI)
    if width <= 0 or height <= 0 or width * height * 4 != len(raw):
        fig.savefig(out_png, dpi=DPI)
        return
    rgba = np.frombuffer(raw, np.uint8).reshape(height, width, 4)
    Path(out_png).write_bytes(_png_bytes(rgba, DPI, f"Matplotlib version{matplotlib.__version__}, "
                                                    "https://matplotlib.org/"))


def _png_bytes(rgba: np.ndarray, dpi: float, software: str) -> bytes:
    """An 8-bit RGBA PNG (ISO/IEC 15948) of ``rgba`` (rows from the top): every row unfiltered
    (filter type 0), zlib's default level 6, with its resolution (``pHYs``, pixels per metre from
    ``dpi``) and a ``Software`` text chunk, as matplotlib writes them."""
    import struct
    import zlib

    height, width, _ = rgba.shape
    rows = np.zeros((height, 1 + 4 * width), np.uint8)    # each row: filter byte 0, then its pixels
    rows[:, 1:] = rgba.reshape(height, 4 * width)

    def chunk(kind: bytes, data: bytes) -> bytes:
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data))

    per_metre = int(dpi / 0.0254 + 0.5)
    return b"".join((
        b"\x89PNG\r\n\x1a\n",
        chunk(b"IHDR", struct.pack(">IIBBBBB", width, height, 8, 6, 0, 0, 0)),   # 8 bits, RGBA
        chunk(b"pHYs", struct.pack(">IIB", per_metre, per_metre, 1)),           # unit: metre
        chunk(b"tEXt", b"Software\0" + software.encode("latin-1", "replace")),
        # the array itself, no copy to bytes (an ndarray is a buffer; numpy's stubs say so for 3.12+ only)
        chunk(b"IDAT", zlib.compress(rows, 6)),  # type: ignore[arg-type]
        chunk(b"IEND", b""),
    ))


def _text(value: Any) -> str | None:
    """A short label from a meta entry (a string, or a dict with a name/type)."""
    if value is None:
        return None
    if isinstance(value, dict):
        for key in ("name", "type", "law", "kind"):
            if isinstance(value.get(key), str):
                return value[key]
        return None
    return str(value)


def _labels(meta: dict[str, Any]) -> tuple[str, str, str]:
    """(mission name, law, model) from the log's meta, '?' when absent."""
    mission = None
    for key in ("mission", "mission_name", "name"):
        mission = _text(meta.get(key))
        if mission:
            break
    guidance = g if isinstance(g := meta.get("guidance"), dict) else {}
    law = _text(guidance.get("law")) or _text(meta.get("law"))
    model = _text(meta.get("model")) or _text(meta.get("vehicle_model"))
    return mission or "?", law or "?", model or "?"


def _final_time_s(flight: FlightLog) -> float:
    """Largest finite state time over all runs (s), 0 if there is none."""
    t_end = 0.0
    for run in flight.runs:
        st = run.channels.get("state")
        if st is not None and len(st["t_s"]):
            t = np.asarray(st["t_s"], float)
            t = t[np.isfinite(t)]
            if t.size:
                t_end = max(t_end, float(t.max()))
    return t_end


def _curve_extent_ne(path2d, t_s: float) -> tuple[float, float, float, float] | None:
    """World (north_min, north_max, east_min, east_max) of the curve's extent hint at t_s."""
    hint = path2d.curve.extent_hint()
    if hint is None:
        return None
    xs = np.array([hint[0], hint[0], hint[1], hint[1]])
    ys = np.array([hint[2], hint[3], hint[2], hint[3]])
    n, e = path2d.frame.to_world(xs, ys, t_s)
    return float(n.min()), float(n.max()), float(e.min()), float(e.max())


def _track_bounds(flight: FlightLog, path2d, t_end: float, moving: bool
                  ) -> tuple[float, float, float, float]:
    """Plot box (north_min, north_max, east_min, east_max) holding tracks and curve."""
    ns, es = [], []
    for run in flight.runs:
        st = run.channels.get("state")
        if st is None:
            continue
        n, e = np.asarray(st["north_m"], float), np.asarray(st["east_m"], float)
        ok = np.isfinite(n) & np.isfinite(e)
        ns.append(n[ok])
        es.append(e[ok])
    for t in ((0.0, t_end) if moving else (t_end,)):
        ext = _curve_extent_ne(path2d, t)
        if ext is not None:
            ns.append(np.array(ext[:2]))
            es.append(np.array(ext[2:]))
    n_all = np.concatenate(ns) if ns else np.zeros(0)
    e_all = np.concatenate(es) if es else np.zeros(0)
    if n_all.size == 0:
        return -100.0, 100.0, -100.0, 100.0
    nmin, nmax = float(n_all.min()), float(n_all.max())
    emin, emax = float(e_all.min()), float(e_all.max())
    span = max(nmax - nmin, emax - emin, 20.0)
    m = MARGIN_FRACTION * span
    # centre a box at least `span` wide on each axis, so unbounded curves show too
    nc, ec = 0.5 * (nmin + nmax), 0.5 * (emin + emax)
    hn = max(0.5 * (nmax - nmin), 0.25 * span) + m
    he = max(0.5 * (emax - emin), 0.25 * span) + m
    return nc - hn, nc + hn, ec - he, ec + he


def plot_track(flight: FlightLog, out_png) -> Path:
    """Top view (East right, North up, metres): path curve, runs, guiding field.

    The curve is drawn at the final time; for a moving frame also faintly at
    t = 0.  Each run's start is a circle and its end a square, labelled with the
    run name.  For the GVF law a sparse quiver shows the unit guiding direction
    at the final time.  Returns the PNG path.
    """
    from uavguide.metrics import curve_polyline_ne
    from uavguide.paths.spec import path_from_spec

    plt = _pyplot()
    out_png = Path(out_png)
    path2d = path_from_spec(flight.path)
    fr = path2d.frame
    moving = fr.velocity_north_m_s != 0.0 or fr.velocity_east_m_s != 0.0
    t_end = _final_time_s(flight)
    bounds = _track_bounds(flight, path2d, t_end, moving)
    nmin, nmax, emin, emax = bounds
    mission, law, model = _labels(flight.meta)

    fig, ax = plt.subplots(figsize=(8.0, 8.0))
    try:
        if moving:
            for i, pl in enumerate(curve_polyline_ne(path2d, 0.0, bounds)):
                ax.plot(pl[:, 1], pl[:, 0], color="0.3", lw=1.0, alpha=0.3, ls="--",
                        label="path at t = 0 s" if i == 0 else None)
        for i, pl in enumerate(curve_polyline_ne(path2d, t_end, bounds)):
            ax.plot(pl[:, 1], pl[:, 0], color="k", lw=1.8,
                    label=f"path at t = {t_end:.1f} s" if i == 0 else None)

        from uavguide.laws import law_from_meta

        logged = law_from_meta(flight.meta.get("guidance"))
        gn, ge = np.meshgrid(np.linspace(nmin, nmax, QUIVER_N), np.linspace(emin, emax, QUIVER_N), indexing="ij")
        field = logged.field_ne(path2d, gn, ge, t_end) if logged is not None else None
        if field is not None:
            dn, de = field
            ax.quiver(ge, gn, de, dn, color="tab:gray", alpha=0.55, pivot="mid",
                      angles="xy", scale_units="xy",
                      scale=QUIVER_N / (0.6 * max(nmax - nmin, emax - emin)),
                      width=0.0025, label="guiding field")

        colors = plt.rcParams["axes.prop_cycle"].by_key().get("color", ["C0"])
        for k, run in enumerate(flight.runs):
            st = run.channels.get("state")
            if st is None or len(st["t_s"]) == 0:
                continue
            n, e = np.asarray(st["north_m"], float), np.asarray(st["east_m"], float)
            ok = np.isfinite(n) & np.isfinite(e)
            if not ok.any():
                continue
            n, e = n[ok], e[ok]
            c = colors[k % len(colors)]
            ax.plot(e, n, color=c, lw=1.3, label=f"{run.name} ({run.status})")
            ax.plot(e[0], n[0], "o", color=c, ms=7, mfc="white", mew=2)
            ax.plot(e[-1], n[-1], "s", color=c, ms=7)
            ax.annotate(run.name, (e[0], n[0]), textcoords="offset points", xytext=(6, 6),
                        color=c, fontsize=8)
        ax.plot([], [], "o", color="0.4", mfc="white", mew=2, label="start")
        ax.plot([], [], "s", color="0.4", label="end")

        ax.set_xlim(emin, emax)
        ax.set_ylim(nmin, nmax)
        ax.set_aspect("equal", adjustable="box")
        ax.set_xlabel("East [m]")
        ax.set_ylabel("North [m]")
        ax.set_title(f"{mission}: law {law}, model {model}")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize=8, framealpha=0.85)
        _save(fig, out_png)
    finally:
        plt.close(fig)
    return out_png


def plot_errors(flight: FlightLog, out_png, cross_track: dict | None = None) -> Path:
    """Three stacked panels against t (s): the law's tracking error, the Euclidean
    cross-track error (m) and the roll command (deg) with the roll limit dashed (for the
    kinematic unicycle, which has no roll, the law's turn-rate command in deg/s instead).

    One line per run; the time before ``meta["steady_after_s"]`` (if given) is
    shaded as the transient.  ``cross_track`` (run name -> array, from
    ``uavguide.metrics.cross_track_by_run``) skips recomputing the errors.  Returns the PNG path.
    """
    from uavguide.metrics import cross_track_m
    from uavguide.paths.spec import path_from_spec

    plt = _pyplot()
    out_png = Path(out_png)
    path2d = path_from_spec(flight.path)
    mission, law, model = _labels(flight.meta)
    limits = lim if isinstance(lim := flight.meta.get("limits"), dict) else {}
    roll_limit_rad = limits.get("roll_limit_rad")
    steady_s = flight.meta.get("steady_after_s")

    # the kinematic unicycle flies the law's turn rate directly (it has no roll): show that
    turn_rate_panel = flight.meta.get("model") == "unicycle"
    fig, axes = plt.subplots(3, 1, figsize=(9.0, 8.0), sharex=True)
    ax_e, ax_x, ax_r = axes
    try:
        colors = plt.rcParams["axes.prop_cycle"].by_key().get("color", ["C0"])
        t_min = math.inf
        for k, run in enumerate(flight.runs):
            c = colors[k % len(colors)]
            diag = run.channels.get("diagnostics")
            if diag is not None and "tracking_error" in diag:
                ax_e.plot(diag["t_s"], diag["tracking_error"], color=c, lw=1.0, label=run.name)
                if len(diag["t_s"]):
                    t_min = min(t_min, float(np.nanmin(diag["t_s"])))
            st = run.channels.get("state")
            if st is not None and len(st["t_s"]):
                t = np.asarray(st["t_s"], float)
                n, e = np.asarray(st["north_m"], float), np.asarray(st["east_m"], float)
                ok = np.isfinite(t) & np.isfinite(n) & np.isfinite(e)
                if ok.any():
                    if cross_track is not None and run.name in cross_track and ok.all():
                        xt = cross_track[run.name]
                    else:
                        xt = cross_track_m(path2d, t[ok], n[ok], e[ok])
                    ax_x.plot(t[ok], xt, color=c, lw=1.0, label=run.name)
                    t_min = min(t_min, float(t[ok].min()))
            cmd = run.channels.get("command")
            if turn_rate_panel and cmd is not None and "heading_rate_cmd_rad_s" in cmd:
                ax_r.plot(cmd["t_s"], np.degrees(np.asarray(cmd["heading_rate_cmd_rad_s"], float)),
                          color=c, lw=1.0, label=run.name)
            elif cmd is not None and "roll_rad" in cmd:
                ax_r.plot(cmd["t_s"], np.degrees(np.asarray(cmd["roll_rad"], float)), color=c,
                          lw=1.0, label=run.name)
        if roll_limit_rad is not None and not turn_rate_panel:
            lim_deg = math.degrees(float(roll_limit_rad))
            ax_r.axhline(lim_deg, color="k", ls="--", lw=1.0, label=f"limit ±{lim_deg:.0f}°")
            ax_r.axhline(-lim_deg, color="k", ls="--", lw=1.0)
        if steady_s is not None:
            t0 = 0.0 if not math.isfinite(t_min) else min(0.0, t_min)
            for i, ax in enumerate(axes):
                ax.axvspan(t0, float(steady_s), color="0.85", alpha=0.5, lw=0,
                           label="transient" if i == 0 else None)

        ax_e.set_ylabel("tracking error e\n[unit of phi]")
        ax_x.set_ylabel("cross-track [m]")
        ax_r.set_ylabel("turn-rate command u [deg/s]" if turn_rate_panel else "roll command [deg]")
        ax_r.set_xlabel("t [s]")
        ax_e.set_title(f"{mission}: law {law}, model {model}")
        for ax in axes:
            ax.grid(True, alpha=0.3)
        for ax in (ax_e, ax_r):
            if ax.get_legend_handles_labels()[0]:
                ax.legend(loc="upper right", fontsize=8)
        _save(fig, out_png)
    finally:
        plt.close(fig)
    return out_png


def plot_attitude(flight: FlightLog, out_png) -> Path:
    """Commanded against actual roll and pitch (deg) against t (s), one colour per run
    (commands dashed); for JSBSim flights also the surfaces (deg) and throttle.
    Returns the PNG path."""
    plt = _pyplot()
    out_png = Path(out_png)
    mission, law, model = _labels(flight.meta)
    with_surfaces = any("surfaces" in r.channels for r in flight.runs)
    rows = 4 if with_surfaces else 2
    fig, axes = plt.subplots(rows, 1, figsize=(9.0, 2.6 * rows + 1.0), sharex=True)
    try:
        colors = plt.rcParams["axes.prop_cycle"].by_key().get("color", ["C0"])
        for k, run in enumerate(flight.runs):
            c = colors[k % len(colors)]
            st, cmd = run.channels["state"], run.channels["command"]
            for ax, actual, commanded in ((axes[0], "roll_rad", "roll_rad"), (axes[1], "pitch_rad", "pitch_rad")):
                ax.plot(st["t_s"], np.degrees(st[actual]), color=c, lw=1.0, label=f"{run.name} actual")
                ax.plot(cmd["t_s"], np.degrees(cmd[commanded]), color=c, lw=1.0, ls="--",
                        label=f"{run.name} command")
            srf = run.channels.get("surfaces")
            if srf is not None:
                for name, ls in (("aileron_rad", "-"), ("elevator_rad", "--"), ("rudder_rad", ":")):
                    axes[2].plot(srf["t_s"], np.degrees(srf[name]), color=c, lw=0.9, ls=ls,
                                 label=f"{run.name} {name[:-4]}")
                axes[3].plot(srf["t_s"], srf["throttle"], color=c, lw=1.0, label=run.name)
        axes[0].set_ylabel("roll [deg]")
        axes[1].set_ylabel("pitch [deg]")
        if with_surfaces:
            axes[2].set_ylabel("surfaces [deg]")
            axes[3].set_ylabel("throttle [0-1]")
        axes[-1].set_xlabel("t [s]")
        axes[0].set_title(f"{mission}: attitude, law {law}, model {model}")
        for ax in axes:
            ax.grid(True, alpha=0.3)
            if ax.get_legend_handles_labels()[0]:
                ax.legend(loc="upper right", fontsize=7, ncol=2)
        _save(fig, out_png)
    finally:
        plt.close(fig)
    return out_png


def _geometry(flight: FlightLog, run_name: str) -> list[np.ndarray]:
    geo = flight.meta.get("geometry_ned_m", {})
    segs: list[Any] = geo.get(run_name) or next(iter(geo.values()), [])
    return [np.asarray(s, float) for s in segs if len(s) >= 2]


def plot_track3d(flight: FlightLog, out_top_png, out_3d_png) -> list[Path]:
    """3-D paths: a top view (East right, North up) with each primitive of the path in its
    own colour and the trajectory coloured by the primitive that was active, and a 3-D
    view of path and trajectory (altitude above home up).  Returns both PNG paths."""
    plt = _pyplot()
    mission, law, model = _labels(flight.meta)
    cmap = plt.get_cmap("tab10")
    out_top_png, out_3d_png = Path(out_top_png), Path(out_3d_png)
    fig, ax = plt.subplots(figsize=(8.5, 8.0))
    try:
        for r_i, run in enumerate(flight.runs):
            for i, seg in enumerate(_geometry(flight, run.name)):
                ax.plot(seg[:, 1], seg[:, 0], color=cmap(i % 10), lw=3.0, alpha=0.35,
                        label=f"primitive {i}" if r_i == 0 and i < 10 else None)
            st = run.channels["state"]
            active = run.channels.get("hgvf", {}).get("active_index")
            if active is not None and len(active) == len(st["t_s"]):
                idx = np.asarray(active, int)
                for i in np.unique(idx):
                    m = np.where(idx == i, 1.0, np.nan)
                    ax.plot(st["east_m"] * m, st["north_m"] * m, color=cmap(int(i) % 10), lw=1.2)
            else:
                ax.plot(st["east_m"], st["north_m"], color="k", lw=1.0)
            ax.plot(st["east_m"][0], st["north_m"][0], "o", mfc="none", mec="k", ms=8,
                    label="start" if r_i == 0 else None)
            ax.plot(st["east_m"][-1], st["north_m"][-1], "s", color="k", ms=6,
                    label=f"end ({run.status})" if r_i == 0 else None)
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("East [m]")
        ax.set_ylabel("North [m]")
        ax.set_title(f"{mission}: top view, law {law}, model {model}\n(trajectory coloured by the active primitive)")
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize=7)
        _save(fig, out_top_png)
    finally:
        plt.close(fig)
    fig = plt.figure(figsize=(8.5, 7.0))
    try:
        ax3 = fig.add_subplot(projection="3d")
        for run in flight.runs:
            for i, seg in enumerate(_geometry(flight, run.name)):
                ax3.plot(seg[:, 1], seg[:, 0], -seg[:, 2], color=cmap(i % 10), lw=2.5, alpha=0.4)
            st = run.channels["state"]
            ax3.plot(st["east_m"], st["north_m"], -st["down_m"], color="k", lw=1.0, label=run.name)
        ax3.set_xlabel("East [m]")
        ax3.set_ylabel("North [m]")
        ax3.set_zlabel("altitude [m]")
        ax3.set_title(f"{mission}: 3-D trajectory (black) and path (colours)")
        _save(fig, out_3d_png)
    finally:
        plt.close(fig)
    return [out_top_png, out_3d_png]


def plot_errors3d(flight: FlightLog, out_png, components: dict | None = None) -> Path:
    """3-D paths: distance to the path, its lateral and vertical parts (m), roll and
    flight-path commands (deg) with their limits, against t (s)."""
    from uavguide.metrics import cross_track_3d_by_run

    plt = _pyplot()
    out_png = Path(out_png)
    mission, law, model = _labels(flight.meta)
    comps = components if components is not None else cross_track_3d_by_run(flight)
    limits = flight.meta.get("limits", {})
    fig, axes = plt.subplots(4, 1, figsize=(9.0, 10.0), sharex=True)
    try:
        colors = plt.rcParams["axes.prop_cycle"].by_key().get("color", ["C0"])
        for k, run in enumerate(flight.runs):
            c = colors[k % len(colors)]
            t = run.channels["state"]["t_s"]
            dist, lat, vert = comps[run.name]
            axes[0].plot(t, dist, color=c, lw=1.0, label=run.name)
            axes[1].plot(t, lat, color=c, lw=1.0, label=f"{run.name} lateral")
            axes[1].plot(t, vert, color=c, lw=1.0, ls="--", label=f"{run.name} vertical (+ above)")
            cmd = run.channels["command"]
            axes[2].plot(cmd["t_s"], np.degrees(cmd["roll_rad"]), color=c, lw=1.0, label=run.name)
            axes[3].plot(cmd["t_s"], np.degrees(cmd["flight_path_rad"]), color=c, lw=1.0, label=run.name)
        for ax, key in ((axes[2], "roll_limit_rad"), (axes[3], "flight_path_limit_rad")):
            if key in limits:
                lim = math.degrees(float(limits[key]))
                ax.axhline(lim, color="k", ls="--", lw=1.0)
                ax.axhline(-lim, color="k", ls="--", lw=1.0)
        steady_s = flight.meta.get("steady_after_s")
        for ax in axes:
            if steady_s is not None:
                ax.axvspan(0.0, float(steady_s), color="0.85", alpha=0.5, lw=0)
            ax.grid(True, alpha=0.3)
            if ax.get_legend_handles_labels()[0]:
                ax.legend(loc="upper right", fontsize=7)
        axes[0].set_ylabel("distance to path [m]")
        axes[0].set_yscale("symlog", linthresh=1.0)
        axes[1].set_ylabel("lateral / vertical [m]")
        axes[2].set_ylabel("roll command [deg]")
        axes[3].set_ylabel("flight-path cmd [deg]")
        axes[3].set_xlabel("t [s]")
        axes[0].set_title(f"{mission}: law {law}, model {model}")
        _save(fig, out_png)
    finally:
        plt.close(fig)
    return out_png


def plot_wind(flight: FlightLog, out_png) -> Path | None:
    """The wind of the flight, North, East and Down (m/s) against t (s), per run: the wind the
    aircraft felt (ground velocity minus air velocity, from the log), the wind estimate
    guidance was handed, and the mission's mean wind. None when the log has no ``air``
    channel (a log of a real flight). Returns the PNG path."""
    runs = [r for r in flight.runs if "air_v_north_m_s" in r.channels.get("air", {})]
    if not runs:
        return None
    plt = _pyplot()
    out_png = Path(out_png)
    mission, law, model = _labels(flight.meta)
    mean = flight.meta.get("wind_ned_m_s") or [0.0, 0.0, 0.0]
    fig, axes = plt.subplots(3, 1, figsize=(9.0, 7.5), sharex=True)
    try:
        colors = plt.rcParams["axes.prop_cycle"].by_key().get("color", ["C0"])
        for k, run in enumerate(runs):
            c = colors[k % len(colors)]
            st, air = run.channels["state"], run.channels["air"]
            for ax, axis in zip(axes, ("north", "east", "down")):
                ax.plot(st["t_s"], st[f"v_{axis}_m_s"] - air[f"air_v_{axis}_m_s"], color=c, lw=0.8,
                        label=f"{run.name} felt (ground - air velocity)")
                ax.plot(st["t_s"], st[f"wind_{axis}_m_s"], color=c, lw=1.2, ls="--",
                        label=f"{run.name} estimate handed to guidance")
        for ax, axis, m in zip(axes, ("North", "East", "Down"), mean):
            ax.axhline(m, color="k", lw=0.8, ls=":", label="mission mean wind")
            ax.set_ylabel(f"wind {axis} [m/s]")
            ax.grid(True, alpha=0.3)
            ax.legend(loc="upper right", fontsize=7, ncol=3)
        axes[-1].set_xlabel("t [s]")
        axes[0].set_title(f"{mission}: wind, law {law}, model {model}")
        _save(fig, out_png)
    finally:
        plt.close(fig)
    return out_png


def cross_track_of(flight: FlightLog) -> dict:
    """:func:`uavguide.metrics.cross_track_by_run` (here so that a renderer of
    :mod:`uavguide.plot_pool` can compute it for :func:`uavguide.outputs.write_flight_outputs`
    while the others draw: the same function on the same data)."""
    from uavguide.metrics import cross_track_by_run

    return cross_track_by_run(flight)


def prepare_cross_track() -> int:
    """Import the numeric cross-track method's KD-tree (scipy.spatial, about 0.2-0.5 s): a
    renderer's job while the aircraft flies, before it is given :func:`cross_track_of`.
    Returns the id of the process it ran in."""
    import os

    import scipy.spatial  # noqa: F401

    return os.getpid()


def warm_up() -> None:
    """Pay matplotlib's first-figure costs (the font cache read, the Agg canvas, the text
    layout caches) on a figure written nowhere: a renderer's while the aircraft flies.  Leaves
    no state that changes another figure's pixels (tests/reports/test_plot_pool.py compares them)."""
    import io

    plt = _pyplot()
    fig, ax = plt.subplots(figsize=(2, 1.5))
    try:
        ax.plot([0.0, 1.0], [0.0, 1.0], label="x")
        ax.set_xlabel("t [s]")
        ax.set_title("warm")
        ax.legend(fontsize=7)
        fig.tight_layout()
        fig.savefig(io.BytesIO(), format="rgba", dpi=DPI)
    finally:
        plt.close(fig)


def plot_all(flight: FlightLog, out_dir, cross_track: dict | None = None) -> list[Path]:
    """Write the figures into ``out_dir`` (created if needed): ``track.png``, ``errors.png`` and
    ``attitude.png``, and ``wind.png`` for simulated flights; for 3-D paths ``track.png`` is the
    top view and ``track3d.png`` is added."""
    return start_plots(flight, out_dir)(cross_track)


#: the figures in the order they are handed to renderers: the longest first (measured on the
#: seed sinusoid's 300 s flight: attitude 0.25 s, wind 0.2 s, errors 0.14 s, track 0.11 s), so
#: that two renderers finish together
DRAW_ORDER = ("plot_track3d", "plot_attitude", "plot_wind", "plot_errors3d", "plot_errors", "plot_track")


def start_plots(flight: FlightLog, out_dir, pool=None, *,
                cross_track: dict | None | bool = False) -> Callable[[dict | None], list[Path]]:
    """:func:`plot_all` in two steps, so that the figures can be drawn while the caller works:
    the figures start now in ``pool`` (a :class:`uavguide.plot_pool.PlotPool`; None: nothing
    starts now), longest first (``DRAW_ORDER``), and the returned call ``finish(cross_track)``
    returns the paths, in :func:`plot_all`'s order.  The 2-D errors figure needs the
    cross-track error: given here (``cross_track``: a dict, or None to have the figure compute
    it), it starts with the others; left out (False), it starts in ``finish``."""
    from uavguide.metrics import is_3d
    from uavguide.plot_pool import draw

    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    three_d = is_3d(flight.path)
    jobs: list[tuple] = [("plot_track3d", flight, out_dir / "track.png", out_dir / "track3d.png"),
                         ("plot_errors3d", flight, out_dir / "errors.png")] if three_d else [
        ("plot_track", flight, out_dir / "track.png")]
    jobs += [("plot_attitude", flight, out_dir / "attitude.png"), ("plot_wind", flight, out_dir / "wind.png")]
    errors_now = not three_d and cross_track is not False
    if errors_now:
        jobs.insert(1, ("plot_errors", flight, out_dir / "errors.png", cross_track))
    started: dict[str, Callable[[], Any]] = {}
    if pool is not None:
        for job in sorted(jobs, key=lambda j: DRAW_ORDER.index(j[0])):
            started[job[0]] = draw(pool, *job)

    def finish(cross_track: dict | None = None) -> list[Path]:
        todo = list(jobs)
        if not three_d and not errors_now:      # the errors figure, with the caller's cross-track error
            todo.insert(1, ("plot_errors", flight, out_dir / "errors.png", cross_track))
        pending = [started.get(job[0]) or draw(pool, *job) for job in todo]
        track, errors, attitude, wind = (cast(Any, p()) for p in pending)   # (each plot's own result)
        out = (track if three_d else [track]) + [errors, attitude]
        return out + ([wind] if wind is not None else [])

    return finish


__all__ = ["plot_track", "plot_errors", "plot_attitude", "plot_track3d", "plot_errors3d", "plot_wind", "plot_all",
           "start_plots", "warm_up", "prepare_cross_track", "cross_track_of"]
