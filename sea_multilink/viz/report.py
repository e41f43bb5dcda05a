"""The run report: one HTML page with the figures and metric tables of a run directory.

A run directory (what ``sea-multilink run`` writes) holds ``log.csv`` with its metadata
sidecar ``log.meta.json`` (robot config, scenario, stages) and ``estimates.csv``, and, from
the main job's other parts, ``identification.txt`` with ``calibration/`` and ``control.txt``
with ``figures/force_steps.png``: those sections appear when their files exist. The report
writes the figures to ``figures/`` (PNG for the page, PDF beside them) and ``report.html``,
whose images are relative links: the folder can be moved or archived as a whole.
"""

from __future__ import annotations

import datetime as _dt
import html
from pathlib import Path

import numpy as np

from sea_multilink.errors import InputError
from sea_multilink.estimation.estimates_file import read_estimates
from sea_multilink.estimation.metrics import Row, evaluate
from sea_multilink.io_utils import atomic_write_text
from sea_multilink.log import read_log, read_meta
from sea_multilink.robot import SeaRobot
from sea_multilink.viz.plots import plot_external_torque, plot_link_state, save_figure

_CSS = """
body { font-family: system-ui, sans-serif; margin: 2em auto; max-width: 1100px; color: #222; }
table { border-collapse: collapse; font-size: 0.85em; margin: 1em 0; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.6em; text-align: right; }
th { background: #f0f0f0; } td.l { text-align: left; }
img { max-width: 100%; border: 1px solid #eee; margin: 0.5em 0; }
.meta { color: #555; font-size: 0.9em; }
.failed { color: #b00020; }
pre { white-space: pre-wrap; font-size: 0.85em; background: #f7f7f7; padding: 0.6em; }
"""


def _fmt(x: float, scale: float = 1.0) -> str:
    return "–" if not np.isfinite(x) else f"{x * scale:.4g}"


def metrics_table_html(rows: list[Row]) -> str:
    """The metric rows of :func:`~sea_multilink.estimation.metrics.evaluate` as an HTML table."""
    head = (
        "<tr><th>quantity</th><th>method</th><th>joint</th><th>RMS err (truth)</th>"
        "<th>max err (truth)</th><th>RMS err (ref)</th><th>max err (ref)</th>"
        "<th>lag, stage 3 [ms]</th><th>max false τ, stage 6 [N·m]</th></tr>"
    )
    body = "".join(
        f"<tr><td class=l>{html.escape(r.quantity)}</td><td class=l>{html.escape(r.method)}</td>"
        f"<td class=l>{html.escape(r.joint)}</td><td>{_fmt(r.rms_truth)}</td>"
        f"<td>{_fmt(r.max_truth)}</td><td>{_fmt(r.rms_ref)}</td><td>{_fmt(r.max_ref)}</td>"
        f"<td>{_fmt(r.lag_stage3, 1e3)}</td><td>{_fmt(r.false_stage6)}</td></tr>"
        for r in rows
    )
    return f"<table>{head}{body}</table>"


def _img(caption: str, src: str) -> str:
    return f"<h3>{html.escape(caption)}</h3><img src='{src}' alt='{html.escape(caption)}'>"


def _optional_sections(run: Path) -> list[str]:
    """Identification and control parts of the main job, where the run directory has them
    (``identification.txt`` + ``calibration/*.png``, ``control.txt`` + Figure 18)."""
    parts: list[str] = []
    failures = run / "failures.txt"
    if failures.is_file() and failures.read_text().strip() not in ("", "none"):
        items = "".join(
            f"<li>{html.escape(line)}</li>" for line in failures.read_text().splitlines() if line
        )
        parts.append(
            "<h2 class='failed'>Results that missed their bounds</h2>"
            f"<ul class='failed'>{items}</ul>"
        )
    ident = run / "identification.txt"
    if ident.is_file():
        parts.append("<h2>Identification and calibration</h2>")
        parts.append(f"<pre>{html.escape(ident.read_text())}</pre>")
        for side in ("link", "motor"):
            png = run / "calibration" / f"dynamics_validation_{side}.png"
            if png.is_file():
                parts.append(_img(f"{side.capitalize()}-side validation (Figure 14)",
                                  f"calibration/{png.name}"))  # fmt: skip
        for png in sorted((run / "calibration").glob("*_residuals.png")):
            sensor = png.name.removesuffix("_residuals.png")
            parts.append(_img(f"Accelerometer '{sensor}': calibration residuals",
                              f"calibration/{png.name}"))  # fmt: skip
    control = run / "control.txt"
    if control.is_file():
        parts.append("<h2>Force control</h2>")
        parts.append(f"<pre>{html.escape(control.read_text())}</pre>")
        if (run / "figures" / "force_steps.png").is_file():
            parts.append(_img("Force control steps (Figure 18)", "figures/force_steps.png"))
    return parts


def write_report(run_dir: str | Path, config: str | None = None) -> Path:
    """Write ``run_dir/report.html`` (and ``run_dir/figures/``); returns the page's path.

    Args:
        run_dir: a directory with ``log.csv`` and ``estimates.csv``.
        config: the robot config (path or bundled name); default: the one recorded in the
            log's metadata.
    """
    run = Path(run_dir)
    log_path, est_path = run / "log.csv", run / "estimates.csv"
    for p in (log_path, est_path):
        if not p.is_file():
            raise InputError(
                f"{run}: no {p.name}; a run directory holds log.csv and estimates.csv "
                "(sea-multilink run writes both)"
            )
    meta = read_meta(log_path) or {}
    recorded = config is None
    config = config or meta.get("config")
    if not config:
        raise InputError(f"{log_path}: its metadata names no robot config; pass config=...")
    robot = SeaRobot.from_yaml(str(config))
    name = meta.get("robot")
    if recorded and isinstance(name, str) and name != robot.config.name:
        # logs before 2026-12-17 recorded the config's path relative to the directory they were
        # run from, which the report resolves against today's: it may be another file
        raise InputError(
            f"{log_path}: its side file records robot '{name}' and config '{config}', which "
            f"loads robot '{robot.config.name}' ({robot.config.path}; a relative path is read "
            "from the current directory); give the run's config (--config CONFIG)"
        )
    log = read_log(log_path, robot)
    est = read_estimates(est_path, robot.joint_names)
    stages = meta.get("stages") if isinstance(meta.get("stages"), list) else None
    rows = evaluate(est, log, stages)
    figures = run / "figures"
    figures.mkdir(exist_ok=True)
    main_joint = (
        meta.get("joint") if meta.get("joint") in robot.joint_names else robot.joint_names[0]
    )
    images: list[tuple[str, str]] = []
    save_figure(plot_link_state(log, est, stages, str(main_joint)), figures / "link_state")
    images.append((f"Link state of joint '{main_joint}' (Figure 15)", "figures/link_state.png"))
    for name in robot.joint_names:
        stem = f"external_torque_{name}"
        save_figure(plot_external_torque(log, est, stages, name), figures / stem)
        images.append((f"External torque at joint '{name}' (Figures 16-17)", f"figures/{stem}.png"))
    when = _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M UTC")
    parts = [
        "<!doctype html><html><head><meta charset='utf-8'>",
        f"<title>sea_multilink report: {html.escape(robot.config.name)}</title>",
        f"<style>{_CSS}</style></head><body>",
        f"<h1>{html.escape(robot.config.name)}: "
        f"{html.escape(str(meta.get('scenario', 'run')))}</h1>",
        f"<p class=meta>{len(log.t)} ticks of {log.Ts * 1e3:.3g} ms ({log.duration:.2f} s); "
        f"joints {html.escape(', '.join(robot.joint_names))}; seed {meta.get('seed', '–')}; "
        f"config {html.escape(str(config))}; written {when}</p>",
    ]
    if stages:
        names = meta.get("stage_names") or [str(i + 1) for i in range(len(stages))]
        parts.append(
            "<h2>Stages</h2><table><tr><th>stage</th><th>from [s]</th><th>to [s]</th></tr>"
        )
        parts += [
            f"<tr><td class=l>{i + 1} {html.escape(str(n))}</td>"
            f"<td>{a:.3f}</td><td>{b:.3f}</td></tr>"
            for i, (n, (a, b)) in enumerate(zip(names, stages, strict=False))
        ]
        parts.append("</table>")
    parts.append("<h2>Estimation</h2>")
    parts.append(metrics_table_html(rows))
    parts += [_img(cap, src) for cap, src in images]
    parts += _optional_sections(run)
    parts.append("</body></html>")
    return atomic_write_text(run / "report.html", "\n".join(parts) + "\n")
