"""``player.html``: a self-contained, offline viewer of a run's particle frames.

One HTML file, no network and no libraries: the frames are inlined as base64
float32 arrays and drawn on a canvas by a small script.  Drag rotates (3D) or
pans (1D, 2D; shift-drag pans in 3D), the wheel zooms, the slider and the play
button move through time, the menu colours the particles by speed, density,
pressure or any other scalar field (boundary particles grey), and the scene's
finite walls are drawn as lines.  Large runs are thinned to at most
:data:`MAX_FRAMES` frames and :data:`MAX_POINTS` particles (every k-th), as the
page says.  After each draw the script writes what it drew into the page
(``#status``: frame, time, points, field), which the tests read back from
headless Chromium.
"""

from __future__ import annotations

import base64
import html
import json
from pathlib import Path

import numpy as np

from .boundaries import build_walls
from .io import Trajectory

MAX_FRAMES = 120
MAX_POINTS = 60_000


def _b64(a: np.ndarray) -> str:
    return base64.b64encode(np.ascontiguousarray(a, dtype=np.float32).tobytes()).decode("ascii")


def player_data(tr: Trajectory, cfg) -> dict:
    """What the page inlines: thinned frames (positions [F][N][3] and per-field
    values [F][N] as base64 float32), the species, the walls' polylines."""
    nf = len(tr.time)
    frames = np.unique(np.linspace(0, nf - 1, min(nf, MAX_FRAMES)).round().astype(int))
    stride = max(1, -(-tr.n // MAX_POINTS))
    pick = np.arange(0, tr.n, stride)
    pos = tr.position[frames, ::stride]  # read frame by frame, every stride-th particle
    pos = np.concatenate([pos, np.zeros((*pos.shape[:2], 3 - tr.dim))], axis=2)
    fields = {"speed": np.linalg.norm(tr.velocity[frames, ::stride], axis=2)}
    for name, v in tr.fields.items():
        if name not in ("position", "velocity") and v.ndim == 2:
            fields[name] = v[frames, ::stride]
    from .report import _box_edges, container_box

    fluid = pick < tr.fluid
    # the view: what the particles of every frame and the walls span (not the whole domain)
    walls = build_walls(cfg, str(tr.path)).polygons(pad3=True)
    pts = [pos.reshape(-1, 3)] + walls
    if tr.dim == 3:
        pts += [np.array(container_box(cfg))]
    allp = np.vstack(pts)
    lo, hi = allp.min(axis=0), allp.max(axis=0)
    ranges = {}
    for name, v in fields.items():
        f = v[:, fluid] if fluid.any() else v
        f = f[np.isfinite(f)]
        ranges[name] = [float(f.min()), float(f.max())] if f.size else [0.0, 1.0]
    polys = []
    if tr.dim == 3:  # the container box's edges
        blo, bhi = container_box(cfg)
        polys += [np.array([p, q]).round(9).tolist() for p, q in _box_edges(blo, bhi)]
    polys += [(np.vstack([p, p[:1]]) if len(p) > 2 else p).round(9).tolist() for p in walls]  # closed outlines
    return {
        "name": cfg.name, "dim": tr.dim, "n": int(pick.size), "total": int(tr.n), "stride": int(stride),
        "times": [float(tr.time[k]) for k in frames], "frames_total": int(nf),
        "positions": _b64(pos), "fields": {k: _b64(v) for k, v in fields.items()}, "ranges": ranges,
        "fluid": base64.b64encode(fluid.astype(np.uint8).tobytes()).decode("ascii"),
        "walls": polys, "lo": lo.tolist(), "hi": hi.tolist(),
    }


def write_player(tr: Trajectory, cfg, path: Path) -> Path:
    """Write ``player.html`` for a run."""
    data = player_data(tr, cfg)
    text = _PAGE.replace("__TITLE__", html.escape(f"{cfg.name}: particle player"))
    text = text.replace("__DATA__", json.dumps(data).replace("</", "<\\/"))
    Path(path).write_text(text)
    return Path(path)


_PAGE = r"""<!DOCTYPE html>
<html><head><meta charset="utf-8"><title>__TITLE__</title>
<style>
body{font-family:sans-serif;margin:0;background:#fafafa}
#bar{display:flex;gap:.8em;align-items:center;padding:.5em 1em;background:#eee;flex-wrap:wrap}
#view{display:block;background:#fff;cursor:grab}
#status{font-family:monospace;font-size:12px;margin:.3em 1em;color:#333}
#note{font-size:12px;margin:.3em 1em;color:#555}
input[type=range]{width:22em}
</style></head><body>
<div id="bar">
<b id="name"></b>
<button id="play">play</button>
<input id="frame" type="range" min="0" value="0">
<span id="time"></span>
<label>colour <select id="field"></select></label>
<button id="reset">reset view</button>
</div>
<canvas id="view" width="1000" height="640"></canvas>
<pre id="status">loading</pre>
<p id="note"></p>
<script type="application/json" id="data">__DATA__</script>
<script>
"use strict";
const D = JSON.parse(document.getElementById("data").textContent);
function f32(b64) { const s = atob(b64), u = new Uint8Array(s.length);
  for (let i = 0; i < s.length; i++) u[i] = s.charCodeAt(i); return new Float32Array(u.buffer); }
function u8(b64) { const s = atob(b64), u = new Uint8Array(s.length);
  for (let i = 0; i < s.length; i++) u[i] = s.charCodeAt(i); return u; }
const P = f32(D.positions), F = {}, fluid = u8(D.fluid), N = D.n, NF = D.times.length;
for (const k in D.fields) F[k] = f32(D.fields[k]);
const cv = document.getElementById("view"), cx = cv.getContext("2d");
const slider = document.getElementById("frame"), sel = document.getElementById("field");
slider.max = NF - 1;
document.getElementById("name").textContent = D.name + " (" + D.dim + "D)";
for (const k in D.fields) { const o = document.createElement("option"); o.value = o.textContent = k; sel.appendChild(o); }
document.getElementById("note").textContent =
  N + " of " + D.total + " particles" + (D.stride > 1 ? " (every " + D.stride + "th)" : "") + ", " + NF +
  " of " + D.frames_total + " frames. Drag: " + (D.dim === 3 ? "rotate (shift: pan)" : "pan") +
  "; wheel: zoom. Grey: boundary particles.";
// viridis at 9 stops
const VIR = [[68,1,84],[71,44,122],[59,81,139],[44,113,142],[33,144,141],[39,173,129],[92,200,99],[170,220,50],[253,231,37]];
function colour(t) { if (!(t >= 0)) t = 0; if (t > 1) t = 1; const x = t * 8, i = Math.min(7, Math.floor(x)), f = x - i;
  const a = VIR[i], b = VIR[i + 1]; return "rgb(" + Math.round(a[0] + f * (b[0] - a[0])) + "," +
  Math.round(a[1] + f * (b[1] - a[1])) + "," + Math.round(a[2] + f * (b[2] - a[2])) + ")"; }
const centre = [0, 1, 2].map(a => 0.5 * (D.lo[a] + D.hi[a]));
let extent = 1e-30;
for (let a = 0; a < D.dim; a++) extent = Math.max(extent, 1.15 * (D.hi[a] - D.lo[a]));
if (D.dim === 3) extent = 1.05 * Math.hypot(D.hi[0] - D.lo[0], D.hi[1] - D.lo[1], D.hi[2] - D.lo[2]);  // any rotation fits
let view;
function reset() { view = {yaw: D.dim === 3 ? -0.6 : 0, pitch: D.dim === 3 ? 0.35 : 0, zoom: 0.85, px: 0, py: 0}; }
reset();
function project(x, y, z) {  // rotate about the centre (z up in 3D), then orthographic
  x -= centre[0]; y -= centre[1]; z -= centre[2];
  let sx, sy, depth;
  if (D.dim === 3) {
    const cy = Math.cos(view.yaw), sy_ = Math.sin(view.yaw), cp = Math.cos(view.pitch), sp = Math.sin(view.pitch);
    const xr = cy * x - sy_ * y, yr = sy_ * x + cy * y;
    sx = xr; sy = cp * z - sp * yr; depth = cp * yr + sp * z;
  } else { sx = x; sy = y; depth = 0; }
  const s = view.zoom * Math.min(cv.width, cv.height) / extent;
  return [cv.width / 2 + view.px + s * sx, cv.height / 2 + view.py - s * sy, depth];
}
let order = null;
function draw() {
  const k = +slider.value, name = sel.value, v = F[name], r = D.ranges[name], span = (r[1] - r[0]) || 1;
  cx.clearRect(0, 0, cv.width, cv.height);
  cx.strokeStyle = "#444"; cx.lineWidth = 1.2;
  for (const w of D.walls) { cx.beginPath(); w.forEach((p, i) => { const q = project(p[0], p[1], p[2]);
    if (i) cx.lineTo(q[0], q[1]); else cx.moveTo(q[0], q[1]); }); cx.stroke(); }
  const scr = new Float32Array(3 * N);
  for (let i = 0; i < N; i++) { const o = 3 * (k * N + i), q = project(P[o], P[o + 1], P[o + 2]);
    scr[3 * i] = q[0]; scr[3 * i + 1] = q[1]; scr[3 * i + 2] = q[2]; }
  if (!order) order = new Uint32Array(N).map((_, i) => i);
  if (D.dim === 3) order.sort((a, b) => scr[3 * b + 2] - scr[3 * a + 2]);  // far first
  const spacing = view.zoom * Math.min(cv.width, cv.height) / extent * extent / Math.pow(N, 1 / D.dim);
  const size = Math.max(2, Math.min(D.dim === 3 ? 5 : 8, 0.7 * spacing));
  let drawn = 0;
  for (const i of order) {
    cx.fillStyle = fluid[i] ? colour((v[k * N + i] - r[0]) / span) : "#8c8c8c";
    cx.fillRect(scr[3 * i] - size / 2, scr[3 * i + 1] - size / 2, size, size); drawn++;
  }
  // colour bar
  for (let j = 0; j < 200; j++) { cx.fillStyle = colour(j / 199); cx.fillRect(cv.width - 40, cv.height - 60 - 2 * j, 16, 2); }
  cx.fillStyle = "#000"; cx.font = "12px sans-serif"; cx.textAlign = "right";
  cx.fillText(r[1].toPrecision(4), cv.width - 46, cv.height - 455); cx.fillText(r[0].toPrecision(4), cv.width - 46, cv.height - 58);
  cx.fillText(name, cv.width - 14, cv.height - 470);
  document.getElementById("time").textContent = "t = " + D.times[k].toPrecision(4) + " s (frame " + (k + 1) + "/" + NF + ")";
  document.getElementById("status").textContent = "frame " + k + " t=" + D.times[k] + " points " + drawn + " field " + name;
}
slider.oninput = draw; sel.onchange = draw;
document.getElementById("reset").onclick = () => { reset(); draw(); };
let timer = null;
document.getElementById("play").onclick = function () {
  if (timer) { clearInterval(timer); timer = null; this.textContent = "play"; return; }
  this.textContent = "pause";
  timer = setInterval(() => { slider.value = (+slider.value + 1) % NF; draw(); }, 120);
};
let drag = null;
cv.onmousedown = e => { drag = [e.clientX, e.clientY, e.shiftKey]; cv.style.cursor = "grabbing"; };
window.onmouseup = () => { drag = null; cv.style.cursor = "grab"; };
window.onmousemove = e => { if (!drag) return; const dx = e.clientX - drag[0], dy = e.clientY - drag[1];
  drag[0] = e.clientX; drag[1] = e.clientY;
  if (D.dim === 3 && !drag[2]) { view.yaw += dx * 0.01; view.pitch = Math.max(-1.55, Math.min(1.55, view.pitch + dy * 0.01)); }
  else { view.px += dx; view.py += dy; }
  draw(); };
cv.onwheel = e => { e.preventDefault(); view.zoom *= Math.exp(-e.deltaY * 0.001); draw(); };
const params = new URLSearchParams(location.search);  // ?frame=K&field=NAME&yaw=A: a view to link to
if (params.has("field") && F[params.get("field")]) sel.value = params.get("field");
if (params.has("frame")) slider.value = Math.max(0, Math.min(NF - 1, +params.get("frame")));
if (params.has("yaw")) view.yaw = +params.get("yaw");
draw();
</script></body></html>
"""
