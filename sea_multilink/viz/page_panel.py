"""The time-series panel of the viewer's saved page: τ_ext curves beside the 3D view.

meshcat's static page (``static_html()``) is one HTML file: its viewer's JavaScript, then a
script that creates ``var viewer = new MeshCat.Viewer(...)`` and replays the scene's
commands. :func:`add_panel` adds, before ``</body>``, a self-contained panel (no network: no
CDN, no external file): a ``<select>`` of the joints, an inline SVG drawn by a small script
from the embedded data, and a cursor (a vertical line) that follows the animation's time,
read every display frame from ``viewer.animator.time`` [s] (meshcat 0.3.2's animation player:
0 at the first frame). The 3D pane is narrowed to ``100 - PANEL_WIDTH`` % of the window.

The cursor's log time (``t0 + viewer.animator.time``) is also written to the panel's
``data-cursor`` attribute, so a test (or a user's own script) can read where it is.
"""

from __future__ import annotations

import html
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from sea_multilink.errors import InputError

FloatArray = NDArray[np.float64]

PANEL_WIDTH = 38  # [% of the window] the panel's width; the 3D pane gets the rest
MAX_POINTS = 2000  # samples per curve embedded in the page (evenly spaced ticks)


@dataclass(frozen=True)
class Curve:
    """One series of the panel: ``values`` (N, n_joints) [N·m] at the panel's times."""

    name: str
    label: str
    color: str  # CSS colour
    dashed: bool
    values: FloatArray


def _round(a: FloatArray) -> list[float | None]:
    return [None if not math.isfinite(float(x)) else round(float(x), 5) for x in a]


def panel_html(
    t: FloatArray,
    curves: Sequence[Curve],
    joint_names: Sequence[str],
    selected: str,
    t0: float,
    title: str = "external torque τ_ext [N·m]",
) -> str:
    """The panel's HTML (style, markup, data and script) for the curves at times ``t`` [s].

    Args:
        t: (N,) log times of the samples [s].
        curves: the series, each (N, len(joint_names)).
        joint_names: the joints, in column order; ``selected`` is shown first.
        t0: log time of the animation's first frame [s] (the cursor is at t0 + animation time).
    """
    t = np.asarray(t, dtype=float)
    if selected not in joint_names:
        raise InputError(f"panel joint '{selected}' is not one of {list(joint_names)}")
    for c in curves:
        if c.values.shape != (len(t), len(joint_names)):
            raise InputError(
                f"curve '{c.name}' has shape {c.values.shape}, expected "
                f"{(len(t), len(joint_names))}"
            )
    keep = np.unique(np.linspace(0, len(t) - 1, min(len(t), MAX_POINTS)).round().astype(int))
    data = {
        "t": _round(t[keep]),
        "t0": float(t0),
        "joints": list(joint_names),
        "selected": list(joint_names).index(selected),
        "title": title,
        "curves": [
            {
                "name": c.name,
                "label": c.label,
                "color": c.color,
                "dashed": c.dashed,
                "values": [_round(c.values[keep, j]) for j in range(len(joint_names))],
            }
            for c in curves
        ],
    }
    options = "".join(
        f"<option value='{i}'{' selected' if n == selected else ''}>{html.escape(n)}</option>"
        for i, n in enumerate(joint_names)
    )
    legend = "".join(
        f"<span class='sea-key' data-name='{html.escape(c.name)}'><i style='border-top-color:"
        f"{c.color};border-top-style:{'dashed' if c.dashed else 'solid'}'></i>"
        f"{html.escape(c.label)}</span>"
        for c in curves
    )
    # JSON inside <script>: "</" would end the element, so it is escaped
    payload = json.dumps(data, separators=(",", ":")).replace("</", "<\\/")
    return (
        _STYLE.replace("PANEL_WIDTH", str(PANEL_WIDTH))
        + "<div id='sea-panel' data-cursor=''><div class='sea-head'>joint "
        + f"<select id='sea-joint'>{options}</select></div><div class='sea-head'>{legend}</div>"
        + "<svg id='sea-plot' xmlns='http://www.w3.org/2000/svg'></svg></div>"
        + f"<script id='sea-panel-data' type='application/json'>{payload}</script>"
        + f"<script>{_SCRIPT}</script>"
    )


def add_panel(page: str, panel: str) -> str:
    """``page`` (meshcat's static HTML) with ``panel`` inserted before ``</body>``."""
    at = page.rfind("</body>")
    if at < 0:
        raise InputError("the page has no </body>: not a meshcat static page")
    return page[:at] + panel + page[at:]


_STYLE = """<style>
#meshcat-pane { width: calc(100vw - PANEL_WIDTHvw) !important; }
body > .dg.main { right: PANEL_WIDTHvw !important; }
#sea-panel { position: fixed; top: 0; right: 0; width: PANEL_WIDTHvw; height: 100vh;
  box-sizing: border-box; padding: 30px 8px 8px 8px; background: #fff; color: #222;
  font: 12px system-ui, sans-serif; border-left: 1px solid #ccc; }
#sea-panel .sea-head { margin-bottom: 4px; }
#sea-panel .sea-key { display: inline-block; margin-right: 10px; white-space: nowrap; }
#sea-panel .sea-key i { display: inline-block; width: 20px; margin-right: 4px;
  vertical-align: middle; border-top: 3px solid; }
#sea-plot { width: 100%; height: calc(100% - 48px); }
</style>"""

_SCRIPT = r"""
(function () {
  const D = JSON.parse(document.getElementById("sea-panel-data").textContent);
  const panel = document.getElementById("sea-panel");
  const svg = document.getElementById("sea-plot");
  const NS = "http://www.w3.org/2000/svg";
  const M = {l: 48, r: 8, t: 22, b: 34};
  let joint = D.selected, W = 0, H = 0, t0 = 0, t1 = 1, y0 = -1, y1 = 1, cursor = null;
  function el(tag, attrs, text) {
    const e = document.createElementNS(NS, tag);
    for (const k in attrs) e.setAttribute(k, attrs[k]);
    if (text !== undefined) e.textContent = text;
    svg.appendChild(e);
    return e;
  }
  const X = (t) => M.l + (t - t0) / (t1 - t0) * (W - M.l - M.r);
  const Y = (v) => H - M.b - (v - y0) / (y1 - y0) * (H - M.t - M.b);
  function ticks(a, b, n) {
    const step = Math.pow(10, Math.floor(Math.log10((b - a) / n)));
    const s = [1, 2, 5, 10].map((k) => k * step).find((k) => (b - a) / k <= n);
    const out = [];
    for (let v = Math.ceil(a / s) * s; v <= b + 1e-9 * s; v += s) out.push(v);
    return out;
  }
  function draw() {
    while (svg.firstChild) svg.removeChild(svg.firstChild);
    const box = svg.getBoundingClientRect();
    W = Math.max(box.width, 200); H = Math.max(box.height, 150);
    svg.setAttribute("viewBox", "0 0 " + W + " " + H);
    t0 = D.t[0]; t1 = D.t[D.t.length - 1]; if (!(t1 > t0)) t1 = t0 + 1;
    let lo = Infinity, hi = -Infinity;
    for (const c of D.curves) for (const v of c.values[joint]) if (v !== null) {
      lo = Math.min(lo, v); hi = Math.max(hi, v);
    }
    if (!(hi >= lo)) { lo = -1; hi = 1; }
    const pad = 0.08 * Math.max(hi - lo, 1e-3); y0 = lo - pad; y1 = hi + pad;
    for (const v of ticks(y0, y1, 6)) {
      el("line", {x1: M.l, x2: W - M.r, y1: Y(v), y2: Y(v), stroke: "#e4e4e4"});
      el("text", {x: M.l - 4, y: Y(v) + 4, "text-anchor": "end", "font-size": 10},
        +v.toPrecision(4));
    }
    for (const v of ticks(t0, t1, 6)) {
      el("line", {x1: X(v), x2: X(v), y1: M.t, y2: H - M.b, stroke: "#e4e4e4"});
      el("text", {x: X(v), y: H - M.b + 13, "text-anchor": "middle", "font-size": 10},
        +v.toPrecision(4));
    }
    el("text", {x: (M.l + W - M.r) / 2, y: H - 4, "text-anchor": "middle"}, "time t [s]");
    el("text", {x: M.l, y: 12}, D.title + ", joint '" + D.joints[joint] + "'");
    D.curves.forEach((c) => {
      let d = "", pen = false;
      c.values[joint].forEach((v, i) => {
        if (v === null) { pen = false; return; }
        d += (pen ? "L" : "M") + X(D.t[i]).toFixed(1) + " " + Y(v).toFixed(1);
        pen = true;
      });
      el("path", {d: d, fill: "none", stroke: c.color,
        "stroke-width": c.name === "truth" ? 2.2 : 1.3,
        "stroke-dasharray": c.dashed ? "5 3" : "none", "class": "sea-curve", "data-name": c.name});
    });
    cursor = el("line", {x1: X(t0), x2: X(t0), y1: M.t, y2: H - M.b, stroke: "#000",
      "stroke-width": 1.2, id: "sea-cursor"});
  }
  function follow() {
    const a = (typeof viewer !== "undefined" && viewer.animator) ? viewer.animator : null;
    const t = D.t0 + (a ? a.time : 0);
    const x = X(Math.min(Math.max(t, t0), t1));
    cursor.setAttribute("x1", x); cursor.setAttribute("x2", x);
    panel.setAttribute("data-cursor", t.toFixed(4));
    requestAnimationFrame(follow);
  }
  document.getElementById("sea-joint").addEventListener("change", (e) => {
    joint = +e.target.value; draw();
  });
  window.addEventListener("resize", draw);
  draw();
  requestAnimationFrame(follow);
})();
"""
