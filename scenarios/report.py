"""Reports of a mission: figures, a video and a self-contained ``report.html``.

Written next to ``metrics.json`` by :func:`write_run`:

* ``grid_*.png``: the grid at the snapshot times (end of the sweep, each confirmation or
  discard, the end), probability in colour, the true burning cells outlined, as the paper's
  Fig. 7;
* ``alarm_error.png``: each true alarm's position error against its fire over time with the
  alarm's own 1-sigma and 2-sigma bounds (x and y), as the paper's Fig. 8;
* ``flight_paths.png``: the vehicles' paths over the terrain with the fires, distractors,
  search area and alarms;
* ``frames.png``: sample sensor frames beside their segmentation and ground truth;
* ``mission.avi``: the mission as a video (the confirmer's latest sensor view beside the
  evolving grid, one frame per 2 simulated seconds, MJPG);
* ``report.html``: all of it, images embedded (base64), the metrics, the expectations and the
  confirmer's visits (dispatched, left, monitoring) as tables.

Everything is written to a temporary name and renamed, so a failed run leaves no half file.
"""

from __future__ import annotations

import base64
import html
import json
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from scenarios.mission import MissionLog
from scenarios.output import write_json


def _atomic_png(path: Path, img: np.ndarray) -> None:
    tmp = path.with_name(path.stem + ".tmp.png")
    if not cv2.imwrite(str(tmp), img):
        raise OSError(f"{tmp}: could not write PNG")
    tmp.replace(path)


def grid_image(probability: np.ndarray, footprint: np.ndarray, size_px: int = 400) -> np.ndarray:
    """BGR picture of a grid (north up), the burning cells outlined in cyan."""
    p = np.clip(probability, 0.0, 1.0)[::-1]
    img = cv2.applyColorMap((255 * p).astype(np.uint8), cv2.COLORMAP_INFERNO)
    scale = max(1, size_px // max(p.shape))
    img = cv2.resize(img, (p.shape[1] * scale, p.shape[0] * scale), interpolation=cv2.INTER_NEAREST)
    burning = (np.asarray(footprint)[::-1] > 0).astype(np.uint8)
    if burning.any():
        big = cv2.resize(burning, (img.shape[1], img.shape[0]), interpolation=cv2.INTER_NEAREST)
        contours, _ = cv2.findContours(big, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        cv2.drawContours(img, contours, -1, (255, 255, 0), 1)
        for c in contours:  # a ring around small fires so they show at any scale
            (x, y), r = cv2.minEnclosingCircle(c)
            cv2.circle(img, (int(x), int(y)), int(r + 6), (255, 255, 0), 1)
    return img


def _figures(log: MissionLog, metrics: dict, out: Path) -> list[tuple[str, str]]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    written: list[tuple[str, str]] = []
    # grid snapshots
    for i, (t, label, p, fp) in enumerate(log.snapshots):
        name = f"grid_{i:02d}.png"
        img = grid_image(p, fp)
        cv2.putText(
            img, f"{label} ({t:.0f} s)", (6, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255, 255, 255), 1
        )
        _atomic_png(out / name, img)
        written.append((name, f"Grid at {t:.0f} s: {label}"))
    # Fig. 8: error and sigma over time
    true_alarms = [a for a in metrics["alarms"] if a["matched_fire"] is not None]
    if true_alarms:
        fig, axes = plt.subplots(2, 1, figsize=(7, 5), sharex=True)
        for a in true_alarms:
            hist = log.alarms[a["id"]].history
            ts = np.array([h[0] for h in hist])
            fid = a["matched_fire"]
            from scenarios.scoring import _truth_at

            for k, ax in enumerate(axes):
                err, sig = [], []
                for t, m, c, _, _ in hist:
                    f = _truth_at(log.fire_truth, t).get(fid)
                    err.append(np.nan if f is None else m[k] - f[k])
                    sig.append(np.sqrt(max(c[k, k], 0.0)))
                sig = np.array(sig)
                ax.plot(ts, err, label=f"alarm {a['id']} error")
                ax.fill_between(ts, -2 * sig, 2 * sig, alpha=0.2, label="2 sigma")
                ax.plot(ts, sig, "k:", lw=0.8)
                ax.plot(ts, -sig, "k:", lw=0.8)
                ax.set_ylabel(f"{'xy'[k]} error (m)")
        axes[0].legend(fontsize=7)
        axes[1].set_xlabel("time (s)")
        fig.suptitle("Alarm position estimate against the true fire (Fig. 8)")
        fig.tight_layout()
        fig.savefig(out / "alarm_error.tmp.png", dpi=90)
        plt.close(fig)
        (out / "alarm_error.tmp.png").replace(out / "alarm_error.png")
        written.append(("alarm_error.png", "Alarm error and its 1- and 2-sigma bounds"))
    # flight paths over the terrain
    s = log.scenario
    g = log.geometry
    fig, ax = plt.subplots(figsize=(6, 6))
    size = s.world.terrain.size_m
    from scenarios.mission import scenario_terrain

    terrain = scenario_terrain(s)
    ax.imshow(terrain.elevation_m, origin="lower", extent=(0, size, 0, size), cmap="terrain")
    for name, path in log.paths.items():
        arr = np.array(path)
        ax.plot(arr[:, 1], arr[:, 2], lw=1, label=name)
    x0, x1, y0, y1 = s.mission.search_area_m
    ax.plot([x0, x1, x1, x0, x0], [y0, y0, y1, y1, y0], "w--", lw=0.8, label="search area")
    for f in s.world.fires:  # where it ignited (a spreading fire may have moved to fuel)
        ax.plot(*log.ignitions.get(f.id, f.position_m), "r*", ms=12)
    for d in s.world.distractors:
        ax.plot(*d.position_m, "kx", ms=6)
    for a in metrics["alarms"]:
        colour = {"confirmed": "lime", "discarded": "grey", "pending": "yellow"}[a["status"]]
        ax.plot(a["position_m"][0], a["position_m"][1], "o", mfc="none", mec=colour, ms=10)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.legend(fontsize=7, loc="upper right")
    ax.set_title(f"{s.name}: flight paths (grid {g.shape[1]} x {g.shape[0]} cells)")
    fig.tight_layout()
    fig.savefig(out / "flight_paths.tmp.png", dpi=90)
    plt.close(fig)
    (out / "flight_paths.tmp.png").replace(out / "flight_paths.png")
    written.append(
        ("flight_paths.png", "Flight paths, fires (stars), distractors (crosses), alarms")
    )
    # sample frames
    if log.frames:
        rows = []
        for fr in log.frames:
            img = fr["image"]
            if img.ndim == 2:
                img = cv2.cvtColor(img, cv2.COLOR_GRAY2RGB)
            mask = np.dstack([fr["mask"] * 255] * 3).astype(np.uint8)
            truth = np.dstack([fr["truth"] * 255] * 3).astype(np.uint8)
            row = np.concatenate([img, mask, truth], axis=1)
            row = cv2.resize(row, (960, int(960 * row.shape[0] / row.shape[1])))
            cv2.putText(
                row,
                f"{fr['sensor']} t={fr['time_s']:.0f} s | segmentation | truth",
                (6, 18),
                cv2.FONT_HERSHEY_SIMPLEX,
                0.5,
                (0, 255, 255),
                1,
            )
            rows.append(cv2.cvtColor(row, cv2.COLOR_RGB2BGR))
        _atomic_png(out / "frames.png", np.concatenate(rows, axis=0))
        written.append(("frames.png", "Sample frames: image, segmentation, ground truth"))
    return written


def write_video(log: MissionLog, path: Path, fps: float = 5.0) -> bool:
    """The mission video (sensor view beside the grid); False when no frame could be written."""
    h = 240
    tmp = path.with_name(path.stem + ".tmp.avi")
    writer = cv2.VideoWriter(str(tmp), cv2.VideoWriter_fourcc(*"MJPG"), fps, (2 * h * 4 // 3, h))
    if not writer.isOpened():
        return False
    blank = np.zeros((h, h * 4 // 3, 3), np.uint8)
    fp = log.final_footprint
    for t, view, thumb in log.video:
        p = thumb.astype(np.float32) / 255.0  # the mission keeps uint8 thumbnails
        left = blank.copy()
        if view is not None:
            v = view if view.ndim == 3 else cv2.cvtColor(view, cv2.COLOR_GRAY2RGB)
            left = cv2.cvtColor(cv2.resize(v, (h * 4 // 3, h)), cv2.COLOR_RGB2BGR)
        right = cv2.resize(grid_image(p, fp, h), (h * 4 // 3, h), interpolation=cv2.INTER_NEAREST)
        frame = np.concatenate([left, right], axis=1)
        cv2.putText(
            frame, f"t = {t:.0f} s", (6, 18), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (255, 255, 255), 1
        )
        writer.write(frame)
    writer.release()
    tmp.replace(path)
    return True


def _table(rows: list[tuple[str, Any]]) -> str:
    cells = "".join(
        f"<tr><td>{html.escape(str(k))}</td><td>{html.escape(str(v))}</td></tr>" for k, v in rows
    )
    return f"<table>{cells}</table>"


def write_report(log: MissionLog, metrics: dict, failures: list[str], out: Path) -> Path:
    """Write the figures, the video and ``report.html`` into ``out``."""
    figures = _figures(log, metrics, out)
    video = write_video(log, out / "mission.avi")
    parts = [
        f"<h1>firebench: {html.escape(metrics['scenario'])} (seed {metrics['seed']})</h1>",
        f"<p>{html.escape(log.scenario.description)}</p>",
        "<h2>Outcome</h2>",
        "<p><b>All expectations met.</b></p>"
        if not failures
        else "<ul>" + "".join(f"<li>FAILED: {html.escape(f)}</li>" for f in failures) + "</ul>",
        "<h2>Detection</h2>",
        _table(list(metrics["detection"].items())),
        "<h2>Alarms</h2>",
        _table(
            [
                (
                    a["id"],
                    f"{a['status']} at {a['status_s']} s, raised {a['raised_s']} s, "
                    f"fire {a['matched_fire']}, position {a['position_m'][:2]}, "
                    f"sigma {a['sigma_m']} m",
                )
                for a in metrics["alarms"]
            ]
        ),
        "<h2>Grid</h2>",
        _table(list(metrics["grid"].items())),
        "<h2>Sensors (this run)</h2>",
        _table(list(metrics["sensors"].items())),
        "<h2>Consistency</h2>",
        _table(list(metrics["consistency"].items())),
        "<h2>Confirmer</h2>",
        _table([(f"{t:.1f} s", f"alarm {aid}: {event}") for t, aid, event in log.visits]),
        "<h2>Time</h2>",
        _table(
            [
                ("sim_time_s", metrics["sim_time_s"]),
                ("wall_time_s", metrics["wall_time_s"]),
                ("real_time_factor", metrics["real_time_factor"]),
                *metrics["timings_s"].items(),
            ]
        ),
    ]
    for name, caption in figures:
        data = base64.b64encode((out / name).read_bytes()).decode()
        parts.append(
            f"<figure><img src='data:image/png;base64,{data}'>"
            f"<figcaption>{html.escape(caption)}</figcaption></figure>"
        )
    if video:
        parts.append("<p>Mission video: <a href='mission.avi'>mission.avi</a> (MJPG).</p>")
    parts.append(
        "<h2>metrics.json</h2><pre>" + html.escape(json.dumps(metrics, indent=1)) + "</pre>"
    )
    page = (
        "<!DOCTYPE html><html><head><meta charset='utf-8'><title>firebench report</title>"
        "<style>body{font-family:sans-serif;max-width:1000px;margin:auto}td{padding:2px 8px;"
        "border-bottom:1px solid #ddd}img{max-width:100%}</style></head><body>"
        + "\n".join(parts)
        + "</body></html>"
    )
    path = out / "report.html"
    tmp = path.with_name("report.html.tmp")
    tmp.write_text(page)
    tmp.replace(path)
    return path


def write_run(
    log: MissionLog, metrics: dict, failures: list[str], out: Path, *, report: bool = True
) -> None:
    """The report, the dataset (when the log holds one), then ``metrics.json`` into ``out``.

    ``metrics.json`` is written last, so its presence means the run's outputs are complete;
    the grid snapshots of an earlier run into the same folder are removed first (their count
    differs from run to run), every file is written under a temporary name and renamed.
    """
    out.mkdir(parents=True, exist_ok=True)
    for old in out.glob("grid_[0-9][0-9].png"):
        old.unlink()
    if report:
        write_report(log, metrics, failures, out)
    if log.dataset:
        write_dataset(log, out / "dataset")
    write_json(out / "metrics.json", metrics)


def write_dataset(log: MissionLog, out: Path) -> Path:
    """Every camera frame with its ground-truth mask, depth and poses (PNG, NPZ, index.json).

    Each NPZ holds ``image`` (what the segmenter read: sRGB uint8, or IR counts), ``raw``
    (the sensor's own output: the physical visual chain's uint16 DN), ``depth_m`` and
    ``truth``; the PNG is the display image.
    """
    out.mkdir(parents=True, exist_ok=True)
    index = []
    for i, item in enumerate(log.dataset):
        stem = f"{i:05d}_{item['sensor']}"
        img = item["image"]
        _atomic_png(
            out / f"{stem}.png", img if img.ndim == 2 else cv2.cvtColor(img, cv2.COLOR_RGB2BGR)
        )
        _atomic_png(out / f"{stem}_mask.png", item["truth"].astype(np.uint8) * 255)
        tmp = out / f"{stem}.tmp.npz"
        np.savez_compressed(
            tmp,
            image=item.get("input", item["raw"]),
            raw=item["raw"],
            depth_m=item["depth_m"],
            truth=item["truth"],
        )
        tmp.replace(out / f"{stem}.npz")
        pt, pe, k = item["pose_true"], item["pose_estimate"], item["intrinsics"]
        index.append(
            {
                "time_s": item["time_s"],
                "view": item.get("view", 0),
                "warm_up": bool(item.get("warm_up", False)),
                "sensor": item["sensor"],
                "image": f"{stem}.png",
                "mask": f"{stem}_mask.png",
                "arrays": f"{stem}.npz",
                "intrinsics": {
                    "fx": k.fx_px,
                    "fy": k.fy_px,
                    "cx": k.cx_px,
                    "cy": k.cy_px,
                    "width": k.width_px,
                    "height": k.height_px,
                },
                "pose_true": {
                    "rotation": pt.rotation.tolist(),
                    "position_m": pt.position_m.tolist(),
                },
                "pose_estimate": {
                    "rotation": pe.rotation.tolist(),
                    "position_m": pe.position_m.tolist(),
                    "covariance": pe.covariance.tolist(),
                },
            }
        )
    write_json(out / "index.json", {"frames": index, "scenario": log.scenario.name})
    return out
