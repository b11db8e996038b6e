"""The campaign report: ``report.md`` with PNG figures beside it, and ``report.html`` that
embeds the same figures (base64), from ``results.parquet`` alone (plus the kept logs, or a few
sample flights flown again, for the overlaid tracks).

Per mission and law (and model, when the campaign flies more than one): box plots and CDFs of
the steady cross-track RMS and max (m), the success rate (status ``completed`` or
``path_complete``), the roll effort (``roll_cmd_rms_rad``, rad) and the roll-command saturated
fraction; the paired difference between each law and the campaign's first law on the same
sample, mission and model (every law flew the same sampled conditions), as a mean with a
bootstrap 95 % confidence interval (:func:`bootstrap_ci`: percentile interval,
:data:`BOOTSTRAP_RESAMPLES` resamples of the pairs, seeded, so the report is reproducible);
the steady RMS against the mean wind speed per law (scatter and the binned median); and the
tracks of sample 0 overlaid per mission.

A flight whose steady window was not reached (or that failed) has no steady figures: it counts
in the success rate and nowhere else.  matplotlib is imported by the functions that draw only.
"""

from __future__ import annotations

import base64
import html
import itertools
import json
import math
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from uavguide.campaign.run import FINISHED_OK, flight_dir_name, is_number, read_results

if TYPE_CHECKING:                 # numpy.typing costs about 0.2 s to import: annotations only
    import numpy.typing as npt

__all__ = ["BOOTSTRAP_RESAMPLES", "bootstrap_ci", "paired_differences", "paper_table", "write_report"]

BOOTSTRAP_RESAMPLES = 2000
BOOTSTRAP_SEED = 0
#: most laws whose sample-0 tracks are drawn (or flown again) per mission
MAX_TRACKS = 8
WIND_BINS = 6


# ------------------------------------------------------------------ statistics


def bootstrap_ci(values: Sequence[float] | npt.NDArray[np.float64], *, level: float = 0.95,
                 resamples: int = BOOTSTRAP_RESAMPLES, seed: int = BOOTSTRAP_SEED,
                 stat: Callable = np.mean) -> tuple[float, float]:
    """Percentile bootstrap confidence interval of ``stat`` of ``values`` (for paired
    differences: the values are the per-sample differences, resampled with replacement as
    pairs).  ``numpy.random.default_rng(seed)``: the same data give the same interval."""
    x = np.asarray(values, dtype=float)
    if x.size == 0:
        return (math.nan, math.nan)
    rng = np.random.default_rng(seed)
    idx = rng.integers(0, x.size, size=(resamples, x.size))
    stats = stat(x[idx], axis=1)
    alpha = (1.0 - level) / 2.0
    lo, hi = np.quantile(stats, [alpha, 1.0 - alpha])
    return float(lo), float(hi)


def _group_key(row: dict[str, Any], many_models: bool) -> str:
    return f"{row['label']}/{row['model']}" if many_models else row["label"]


def _groups(rows: list[dict[str, Any]]) -> tuple[list[str], dict[str, list[str]], bool]:
    missions = list(dict.fromkeys(r["mission"] for r in rows))
    many = len({r["model"] for r in rows}) > 1
    keys = {m: list(dict.fromkeys(_group_key(r, many) for r in rows if r["mission"] == m)) for m in missions}
    return missions, keys, many


def _values(rows: list[dict[str, Any]], mission: str, key: str, many: bool,
            column: str) -> npt.NDArray[np.float64]:
    return np.array([r[column] for r in rows if r["mission"] == mission and _group_key(r, many) == key
                     and is_number(r.get(column))], dtype=np.float64)


def paper_table(rows: list[dict[str, Any]]) -> list[list[str]]:
    """Per mission x law (x model): flights, success rate, median and mean steady cross-track RMS,
    median and largest steady max (m) -- the shape of the papers' tables of steady lateral error."""
    missions, keys, many = _groups(rows)
    table = [["mission", "law", "model", "flights", "success", "steady RMS median (m)", "steady RMS mean (m)",
              "steady max median (m)", "steady max worst (m)", "roll cmd RMS median (rad)", "roll sat. median"]]
    for m in missions:
        for key in keys[m]:
            sel = [r for r in rows if r["mission"] == m and _group_key(r, many) == key]
            ok = sum(r["status"] in FINISHED_OK for r in sel)
            rms = _values(rows, m, key, many, "steady_cross_track_rms_m")
            mx = _values(rows, m, key, many, "steady_cross_track_max_m")
            roll = _values(rows, m, key, many, "roll_cmd_rms_rad")
            sat = _values(rows, m, key, many, "roll_cmd_saturated_fraction")

            def f(a, fn, spec=".3f"):
                return format(float(fn(a)), spec) if a.size else "-"
            table.append([m, sel[0]["label"], sel[0]["model"], str(len(sel)), f"{100.0 * ok / len(sel):.0f} %",
                          f(rms, np.median), f(rms, np.mean), f(mx, np.median), f(mx, np.max),
                          f(roll, np.median), f(sat, np.median)])
    return table


def paired_differences(rows: list[dict[str, Any]], column: str = "steady_cross_track_rms_m") -> list[dict[str, Any]]:
    """Each law against the first law of its mission and model, paired by sample index: the
    difference (other - reference, in the column's unit; < 0: the other law did better) over the
    samples where both have the figure, its mean with a bootstrap 95 % interval, its median, and
    the fraction of samples the other law did better."""
    out = []
    missions = list(dict.fromkeys(r["mission"] for r in rows))
    for m in missions:
        for model in dict.fromkeys(r["model"] for r in rows if r["mission"] == m):
            sel = [r for r in rows if r["mission"] == m and r["model"] == model]
            labels = list(dict.fromkeys(r["label"] for r in sel))
            if len(labels) < 2:
                continue
            by: dict[str, dict[int, Any]] = {lab: {r["sample"]: r.get(column) for r in sel if r["label"] == lab}
                                             for lab in labels}
            ref = labels[0]
            for lab in labels[1:]:
                common = sorted(i for i in by[ref] if i in by[lab] and is_number(by[ref][i]) and is_number(by[lab][i]))
                d = np.array([by[lab][i] - by[ref][i] for i in common], dtype=np.float64)
                lo, hi = bootstrap_ci(d) if d.size else (math.nan, math.nan)
                out.append({"mission": m, "model": model, "reference": ref, "law": lab, "pairs": int(d.size),
                            "mean": float(d.mean()) if d.size else math.nan, "ci_lo": lo, "ci_hi": hi,
                            "median": float(np.median(d)) if d.size else math.nan,
                            "better_fraction": float(np.mean(d < 0)) if d.size else math.nan})
    return out


# ------------------------------------------------------------------- figures


def _grid(n: int):
    import matplotlib.pyplot as plt

    cols = min(n, 2)
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(6.5 * cols, 3.8 * rows), squeeze=False)
    for ax in axes.flat[n:]:
        ax.set_visible(False)
    return fig, list(axes.flat[:n])


def _save(fig, path: Path) -> Path:
    import matplotlib.pyplot as plt

    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def _box_figure(rows, column, ylabel, path: Path, log_y: bool = False) -> Path:
    missions, keys, many = _groups(rows)
    fig, axes = _grid(len(missions))
    for ax, m in zip(axes, missions):
        data = [_values(rows, m, k, many, column) for k in keys[m]]
        shown = [(k, d) for k, d in zip(keys[m], data) if d.size]
        if shown:
            ax.boxplot([d for _, d in shown], showfliers=True)
            ax.set_xticks(range(1, len(shown) + 1), [k for k, _ in shown], rotation=20, fontsize=8)
            if log_y and all(float(d.min()) > 0 for _, d in shown):
                ax.set_yscale("log")
        ax.set_title(m, fontsize=10)
        ax.set_ylabel(ylabel)
        ax.grid(True, alpha=0.3)
    return _save(fig, path)


def _cdf_figure(rows, column, xlabel, path: Path) -> Path:
    missions, keys, many = _groups(rows)
    fig, axes = _grid(len(missions))
    for ax, m in zip(axes, missions):
        for k in keys[m]:
            d = np.sort(_values(rows, m, k, many, column))
            if d.size:
                ax.step(d, np.arange(1, d.size + 1) / d.size, where="post", label=k)
        ax.set_title(m, fontsize=10)
        ax.set_xlabel(xlabel)
        ax.set_ylabel("fraction of flights")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    return _save(fig, path)


def _wind_figure(rows, path: Path) -> Path:
    missions, keys, many = _groups(rows)
    fig, axes = _grid(len(missions))
    for ax, m in zip(axes, missions):
        for k in keys[m]:
            sel = [r for r in rows if r["mission"] == m and _group_key(r, many) == k
                   and is_number(r.get("steady_cross_track_rms_m")) and is_number(r.get("wind_speed_m_s"))]
            if not sel:
                continue
            w = np.array([r["wind_speed_m_s"] for r in sel])
            e = np.array([r["steady_cross_track_rms_m"] for r in sel])
            pts = ax.scatter(w, e, s=10, alpha=0.5, label=k)
            edges = np.linspace(w.min(), w.max() + 1e-9, WIND_BINS + 1)
            mids, meds = [], []
            for a, b in itertools.pairwise(edges):
                inside = (w >= a) & (w < b)
                if inside.any():
                    mids.append(0.5 * (a + b))
                    meds.append(float(np.median(e[inside])))
            ax.plot(mids, meds, "-", color=pts.get_facecolor()[0][:3], lw=1.5)
        ax.set_title(m, fontsize=10)
        ax.set_xlabel("mean wind speed (m/s)")
        ax.set_ylabel("steady cross-track RMS (m)")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    return _save(fig, path)


def _diff_figure(diffs, path: Path) -> Path:
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 0.45 * len(diffs) + 1.6))
    names = [f"{d['mission']} ({d['model']}): {d['law']} - {d['reference']}" for d in diffs]
    y = np.arange(len(diffs))
    mean = np.array([d["mean"] for d in diffs])
    lo = np.array([d["ci_lo"] for d in diffs])
    hi = np.array([d["ci_hi"] for d in diffs])
    ax.errorbar(mean, y, xerr=[mean - lo, hi - mean], fmt="o", capsize=3)
    ax.axvline(0.0, color="k", lw=0.8)
    ax.set_yticks(y, names, fontsize=8)
    ax.invert_yaxis()
    ax.set_xlabel("paired difference of steady cross-track RMS (m), mean and bootstrap 95 % CI")
    ax.grid(True, axis="x", alpha=0.3)
    return _save(fig, path)


def _tracks(out: Path, rows, sample_missions: dict[str, Any], refly: bool, say) -> dict[str, list]:
    """mission -> [(label, track)] of sample 0 (``run.track_of``'s mappings): the tracks the
    campaign wrote, else the kept logs, else flown again on the single loop (``refly``)."""
    from uavguide.campaign.run import read_track, track_of
    from uavguide.log.mcap_log import read_flight_log

    tracks: dict[str, list] = {}
    for r in rows:
        if r["sample"] != 0 or len(tracks.get(r["mission"], [])) >= MAX_TRACKS:
            continue
        kept = out / "flights" / flight_dir_name(r["flight_id"]) / "flight.mcap"
        track = None
        try:
            track = read_track(out, r["flight_id"])
            if track is None and kept.is_file():
                track = track_of(read_flight_log(kept, recover=True))
            elif track is None and refly and r["flight_id"] in sample_missions:
                from uavguide.mission.loader import mission_from_data
                from uavguide.sim.runner import SimOptions, fly_mission

                track = track_of(fly_mission(mission_from_data(sample_missions[r["flight_id"]], r["flight_id"]),
                                             SimOptions()).log)
        except Exception as exc:            # noqa: BLE001 - a track is an illustration: say so, draw the others
            say(f"warning: track of {r['flight_id']}: {type(exc).__name__}: {exc}")
        if track is not None:
            tracks.setdefault(r["mission"], []).append((r["label"] if r["model"] == rows[0]["model"]
                                                        else f"{r['label']}/{r['model']}", track))
    return tracks


def _tracks_figure(tracks: dict[str, list], path: Path) -> Path | None:
    from uavguide.metrics import curve_polyline_ne, is_3d
    from uavguide.paths.spec import path_from_spec

    if not tracks:
        return None
    fig, axes = _grid(len(tracks))
    # one colour per law in every panel (a law skipped on a mission leaves its colour unused)
    labels = list(dict.fromkeys(label for items in tracks.values() for label, _ in items))
    colour = {label: f"C{i % 10}" for i, label in enumerate(labels)}
    for ax, (m, items) in zip(axes, tracks.items()):
        ns, es = [], []
        for label, tr in items:
            ax.plot(tr["east_m"], tr["north_m"], lw=1.0, label=label, color=colour[label])
            ns += [float(np.nanmin(tr["north_m"])), float(np.nanmax(tr["north_m"]))]
            es += [float(np.nanmin(tr["east_m"])), float(np.nanmax(tr["east_m"]))]
        tr0 = items[0][1]
        try:
            if is_3d(tr0["path"]):
                for poly in tr0["geometry_ned_m"] or []:
                    p = np.asarray(poly, dtype=float)
                    ax.plot(p[:, 1], p[:, 0], "k--", lw=0.8)
            else:
                pad = 0.1 * max(max(ns) - min(ns), max(es) - min(es), 1.0)
                for poly in curve_polyline_ne(path_from_spec(tr0["path"]), 0.0,
                                              (min(ns) - pad, max(ns) + pad, min(es) - pad, max(es) + pad)):
                    ax.plot(poly[:, 1], poly[:, 0], "k--", lw=0.8)
        except Exception:                 # noqa: BLE001,S110 - the path is context only
            pass
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_title(f"{m}: sample 0", fontsize=10)
        ax.set_xlabel("east (m)")
        ax.set_ylabel("north (m)")
        ax.legend(fontsize=7)
        ax.grid(True, alpha=0.3)
    return _save(fig, path)


# -------------------------------------------------------------------- document


def _md_table(table: list[list[str]]) -> str:
    lines = ["| " + " | ".join(table[0]) + " |", "|" + "---|" * len(table[0])]
    lines += ["| " + " | ".join(r) + " |" for r in table[1:]]
    return "\n".join(lines)


def _html_table(table: list[list[str]]) -> str:
    head = "".join(f"<th>{html.escape(c)}</th>" for c in table[0])
    body = "".join("<tr>" + "".join(f"<td>{html.escape(c)}</td>" for c in r) + "</tr>" for r in table[1:])
    return f"<table><thead><tr>{head}</tr></thead><tbody>{body}</tbody></table>"


def _num(v: float, spec: str = ".3f") -> str:
    return format(v, spec) if is_number(v) else "-"


def write_report(out: str | Path, *, refly_tracks: bool = True, say: Callable[[str], None] | None = None
                 ) -> tuple[Path, Path]:
    """Write ``out/report.md`` (figures as PNGs beside it) and ``out/report.html`` from
    ``out/results.parquet``; returns their paths.  ``refly_tracks``: fly sample 0 of each law
    again on the single loop for the track figure when neither ``OUT/tracks`` nor a kept log has it."""
    import matplotlib

    matplotlib.use("Agg")
    say = say or (lambda line: None)
    out = Path(out)
    rows = read_results(out)
    info = json.loads((out / "plan.json").read_text()) if (out / "plan.json").is_file() else {}
    status_counts: dict[str, int] = {}
    for r in rows:
        status_counts[r["status"]] = status_counts.get(r["status"], 0) + 1
    flown = [r for r in rows if r["status"] not in ("error", "crashed")]
    blocks: list[tuple[str, Any]] = []           # ("h2"|"p"|"table"|"img"|"pre", content)
    blocks.append(("h1", f"Campaign {info.get('name', out.name)}"))
    if info.get("description"):
        blocks.append(("p", " ".join(info["description"].split())))
    blocks.append(("p", f"{len(rows)} flights of {info.get('total', len(rows))} planned; statuses: "
                        + ", ".join(f"{k} {v}" for k, v in sorted(status_counts.items()))
                        + f". Campaign seed {info.get('seed', '?')}, {info.get('runs', '?')} samples; every law "
                          "flew the same sampled conditions (common random numbers)."))
    if info.get("skipped"):
        blocks.append(("p", "Skipped (the law cannot fly the mission's path): "
                            + "; ".join(s.removeprefix("skipped: ") for s in info["skipped"]) + "."))
    errors = [r for r in rows if r["status"] in ("error", "crashed")]
    if errors:
        blocks.append(("p", (f"{len(errors)} flights failed to run; the first: {errors[0]['flight_id']}: "
                            f"{errors[0].get('error')}")))
    if not flown:
        blocks.append(("p", "No flight has figures yet."))
    else:
        blocks.append(("h2", "Steady cross-track error, success, roll effort"))
        blocks.append(("p", ("Steady = after each mission's steady_after_s (default: the second half of the flight). "
                            "Success: status completed or path_complete.")))
        blocks.append(("table", paper_table(flown)))
        figs = [
            ("Steady cross-track RMS (m)", _box_figure(flown, "steady_cross_track_rms_m", "steady RMS (m)",
                                                       out / "steady_rms_box.png")),
            ("Steady cross-track max (m)", _box_figure(flown, "steady_cross_track_max_m", "steady max (m)",
                                                       out / "steady_max_box.png")),
            ("CDF of the steady cross-track RMS", _cdf_figure(flown, "steady_cross_track_rms_m",
                                                              "steady RMS (m)", out / "steady_rms_cdf.png")),
            ("CDF of the steady cross-track max", _cdf_figure(flown, "steady_cross_track_max_m",
                                                              "steady max (m)", out / "steady_max_cdf.png")),
            ("Roll effort: roll command RMS (rad)", _box_figure(flown, "roll_cmd_rms_rad", "roll cmd RMS (rad)",
                                                                out / "roll_effort_box.png")),
            ("Roll command saturated fraction", _box_figure(flown, "roll_cmd_saturated_fraction",
                                                            "saturated fraction", out / "saturation_box.png")),
        ]
        for title, p in figs:
            blocks.append(("h3", title))
            blocks.append(("img", p))
        diffs = paired_differences(flown)
        blocks.append(("h2", "Paired differences between laws"))
        blocks.append(("p", ("Each law minus the first law of the campaign, on the same sample, mission and "
                             "model (steady cross-track RMS, m; negative: the law did better). CI: percentile "
                             f"bootstrap 95 % of the mean over the pairs, {BOOTSTRAP_RESAMPLES} resamples, seed "
                             f"{BOOTSTRAP_SEED}.")))
        if diffs:
            table = [["mission", "model", "law - reference", "pairs", "mean (m)", "95 % CI (m)", "median (m)",
                      "better in"]]
            for d in diffs:
                table.append([d["mission"], d["model"], f"{d['law']} - {d['reference']}", str(d["pairs"]),
                              _num(d["mean"]), f"[{_num(d['ci_lo'])}, {_num(d['ci_hi'])}]", _num(d["median"]),
                              f"{100 * d['better_fraction']:.0f} %" if is_number(d["better_fraction"]) else "-"])
            blocks.append(("table", table))
            if any(d["pairs"] for d in diffs):
                blocks.append(("img", _diff_figure([d for d in diffs if d["pairs"]], out / "paired_diff.png")))
        else:
            blocks.append(("p", "(one law per mission and model: nothing to pair)"))
        blocks.append(("h2", "Steady RMS against the mean wind speed"))
        blocks.append(("img", _wind_figure(flown, out / "rms_vs_wind.png")))
        tracks = _tracks_figure(_tracks(out, flown, info.get("sample0_missions", {}), refly_tracks, say),
                                out / "tracks.png")
        if tracks is not None:
            blocks.append(("h2", "Tracks of sample 0"))
            blocks.append(("img", tracks))
    md_path, html_path = out / "report.md", out / "report.html"
    md, body = [], []
    for kind, c in blocks:
        if kind in ("h1", "h2", "h3"):
            md.append("#" * int(kind[1]) + " " + c)
            body.append(f"<{kind}>{html.escape(c)}</{kind}>")
        elif kind == "p":
            md.append(c)
            body.append(f"<p>{html.escape(c)}</p>")
        elif kind == "table":
            md.append(_md_table(c))
            body.append(_html_table(c))
        elif kind == "img":
            md.append(f"![{c.stem}]({c.name})")
            data = base64.b64encode(c.read_bytes()).decode("ascii")
            body.append(f'<p><img alt="{c.stem}" src="data:image/png;base64,{data}"></p>')
    md_path.write_text("\n\n".join(md) + "\n")
    style = ("body{font-family:sans-serif;max-width:1100px;margin:2em auto}table{border-collapse:collapse}"
             "td,th{border:1px solid #ccc;padding:2px 6px;font-size:12px}img{max-width:100%}")
    html_path.write_text(f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{html.escape(blocks[0][1])}"
                         f"</title><style>{style}</style></head><body>{''.join(body)}</body></html>\n")
    return md_path, html_path


def format_table(table: list[list[str]]) -> str:
    """A table as aligned plain text (the console's copy of the paper-style table)."""
    widths = [max(len(r[i]) for r in table) for i in range(len(table[0]))]
    lines = ["  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip() for r in table]
    lines.insert(1, "-" * len(lines[0]))
    return "\n".join(lines)
