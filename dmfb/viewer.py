"""A solution viewer in one self-contained HTML file: inline SVG and JavaScript, no network.

The page shows the chip, the blockages, the pins and every droplet of one subproblem at one
cycle, with play/pause, a cycle slider, step keys (left/right, Home/End, space, ``z`` for the
3x3 exclusion zones, PageUp/PageDown for the subproblem), hover information (net, source,
position, arrival) and a subproblem selector. The URL hash ``#sub=K&t=T`` opens subproblem K at
cycle T and follows the controls. Each droplet is an SVG ``circle.droplet`` whose ``data-x`` /
``data-y`` attributes hold its chip cell (origin bottom-left, as in the files), so a browser
test can read the positions back from the DOM. Droplets the validator flags at the cycle shown
get a red rim.

>>> from dmfb.model import DropletRoute, Net, Problem, Solution, Subproblem, SubproblemSolution
>>> sub = Subproblem(1, (), (Net("a", ((0, 0),), (2, 0)),))
>>> p = Problem("tiny", 4, 3, (sub,), 5)
>>> s = Solution("tiny", [SubproblemSolution(1, True, [
...     DropletRoute("a", (0, 0), (2, 0), [(0, 0), (1, 0), (2, 0)])])])
>>> page = render_html(p, s)
>>> page.startswith("<!DOCTYPE html>"), "src=" in page, "<link" in page
(True, False, False)
>>> viewer_data(p, s)["subproblems"][0]["tmax"]
2
"""

# ruff: noqa: E501  (the page's inline JavaScript keeps its own line lengths)

from __future__ import annotations

import html
import json

from dmfb.model import Problem, Solution
from dmfb.validate import ILLEGAL_RULES, droplet_label, validate

__all__ = ["render_html", "viewer_data"]


def viewer_data(problem: Problem, solution: Solution) -> dict:
    """The JSON document the page draws from: chip, and per subproblem its blocks, pins,
    routes, arrivals and the validator's violations (by cycle)."""
    by_index = {ss.index: ss for ss in solution.subproblems}
    violations: dict[int, list] = {}
    for v in validate(problem, solution):
        if v.rule in ILLEGAL_RULES:
            violations.setdefault(v.subproblem, []).append(
                {"rule": v.rule, "cycle": v.cycle, "droplets": list(v.droplets),
                 "message": v.message})
    subs = []
    for sub in problem.subproblems:
        ss = by_index.get(sub.index)
        droplets = []
        if ss is not None:
            for d in ss.droplets:
                route = [list(map(int, c)) for c in d.route] or [list(d.source)]
                droplets.append({"net": d.net, "label": droplet_label(d.net, d.source),
                                 "source": list(d.source), "sink": list(d.sink),
                                 "route": route, "arrival": len(route) - 1})
        subs.append({
            "index": sub.index,
            "deadline": problem.deadline(sub),
            "routed": bool(ss and ss.routed),
            "reason": "" if ss is None else ss.reason,
            "missing": ss is None,
            "blocks": [[b.x1, b.y1, b.x2, b.y2, b.name] for b in sub.blocks],
            "nets": [{"name": n.name, "sources": [list(c) for c in n.sources],
                      "sink": list(n.sink), "source_names": list(n.source_names),
                      "sink_name": n.sink_name} for n in sub.nets],
            "droplets": droplets,
            "tmax": max((d["arrival"] for d in droplets), default=0),
            "violations": violations.get(sub.index, []),
        })
    return {"problem": problem.name, "router": solution.router, "seed": solution.seed,
            "width": problem.width, "height": problem.height, "subproblems": subs}


def render_html(problem: Problem, solution: Solution, title: str | None = None) -> str:
    """The whole page: data, style and script inline (opens offline with a double click)."""
    data = json.dumps(viewer_data(problem, solution), separators=(",", ":"))
    data = data.replace("</", "<\\/")  # the JSON sits inside a <script> element
    name = title or f"{problem.name} ({solution.router or 'solution'})"
    return (_PAGE.replace("@TITLE@", html.escape(name)).replace("@DATA@", data)
            .replace("@SCRIPT@", _SCRIPT).replace("@STYLE@", _STYLE))


_STYLE = """
body { font: 14px/1.35 system-ui, sans-serif; margin: 12px; color: #222; background: #fafafa; }
h1 { font-size: 17px; margin: 0 0 8px; }
#bar { display: flex; flex-wrap: wrap; gap: 10px; align-items: center; margin-bottom: 8px; }
#bar input[type=range] { width: 320px; }
#main { display: flex; gap: 16px; align-items: flex-start; }
#chip { background: #fff; border: 1px solid #bbb; }
#side { min-width: 260px; max-width: 360px; }
#info { min-height: 5.5em; padding: 6px; border: 1px solid #ccc; background: #fff;
  white-space: pre-line; }
#viol { color: #b00; white-space: pre-line; margin-top: 8px; font-size: 12px; }
.gridline { stroke: #e4e4e4; stroke-width: 1; }
.block { fill: #9aa3ad; stroke: #59616b; stroke-width: 1; }
.blocklabel { font-size: 10px; fill: #fff; pointer-events: none; }
.sink { fill: none; stroke-width: 2.5; }
.source { fill: none; stroke-width: 1.5; stroke-dasharray: 3 2; }
.pinlabel { font-size: 9px; fill: #333; pointer-events: none; }
.trail { fill: none; stroke-width: 2; opacity: 0.28; }
.zone { fill-opacity: 0.13; stroke-opacity: 0.45; stroke-width: 1; }
.droplet { stroke: #222; stroke-width: 1; cursor: pointer; }
.droplet.arrived { stroke: #222; stroke-width: 2.5; }
.droplet.bad { stroke: #e00; stroke-width: 3.5; }
.hidden { display: none; }
#msg { color: #a60; font-weight: bold; }
kbd { border: 1px solid #aaa; border-radius: 3px; padding: 0 3px; font-size: 12px; }
"""

_PAGE = """<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>@TITLE@</title>
<style>@STYLE@</style>
</head>
<body>
<h1>@TITLE@</h1>
<div id="bar">
  <label>subproblem <select id="sub"></select></label>
  <button id="play" type="button">play</button>
  <button id="prev" type="button" title="previous cycle (left arrow)">&#9664;</button>
  <input id="slider" type="range" min="0" max="0" value="0" aria-label="cycle">
  <button id="next" type="button" title="next cycle (right arrow)">&#9654;</button>
  <span id="cycle">cycle 0 / 0</span>
  <label><input id="zones" type="checkbox"> exclusion zones</label>
  <label><input id="trails" type="checkbox" checked> routes</label>
  <label>speed <select id="speed"><option value="1">1</option><option value="2">2</option>
  <option value="4" selected>4</option><option value="8">8</option><option value="16">16</option>
  </select> cycles/s</label>
  <span id="msg"></span>
</div>
<div id="main">
  <svg id="chip" xmlns="http://www.w3.org/2000/svg"></svg>
  <div id="side">
    <div id="info">Hover over a droplet, a pin or a blockage.</div>
    <div id="viol"></div>
    <p><kbd>&larr;</kbd>/<kbd>&rarr;</kbd> step, <kbd>Home</kbd>/<kbd>End</kbd>,
    <kbd>space</kbd> play/pause, <kbd>z</kbd> zones, <kbd>PgUp</kbd>/<kbd>PgDn</kbd>
    subproblem. The URL keeps <code>#sub=K&amp;t=T</code>.</p>
  </div>
</div>
<script id="dmfb-data" type="application/json">@DATA@</script>
<script>@SCRIPT@</script>
</body>
</html>
"""

_SCRIPT = r"""
(function () {
  "use strict";
  var D = JSON.parse(document.getElementById("dmfb-data").textContent);
  var NS = "http://www.w3.org/2000/svg";
  var W = D.width, H = D.height;
  var S = Math.max(10, Math.min(36, Math.floor(720 / Math.max(W, H))));
  var svg = document.getElementById("chip");
  var slider = document.getElementById("slider");
  var subSel = document.getElementById("sub");
  var info = document.getElementById("info");
  var state = { k: 0, t: 0, playing: false, timer: null };
  var drops = [], zones = [];

  function el(tag, attrs, parent) {
    var e = document.createElementNS(NS, tag);
    for (var a in attrs) e.setAttribute(a, attrs[a]);
    if (parent) parent.appendChild(e);
    return e;
  }
  function px(c) { return [c[0] * S, (H - 1 - c[1]) * S]; }
  function centre(c) { var p = px(c); return [p[0] + S / 2, p[1] + S / 2]; }
  function colour(i, n) { return "hsl(" + Math.round(360 * i / Math.max(n, 1)) + ",70%,50%)"; }
  function fmt(c) { return "(" + c[0] + "," + c[1] + ")"; }
  function at(d, t) { return d.route[Math.min(t, d.route.length - 1)]; }
  function cur() { return D.subproblems[state.k]; }

  D.subproblems.forEach(function (s, i) {
    var o = document.createElement("option");
    o.value = i;
    o.textContent = s.index + " (" + s.nets.length + " nets" +
      (s.missing ? ", not in solution" : s.routed ? ", T=" + s.tmax : ", not routed") + ")";
    subSel.appendChild(o);
  });

  function build() {
    var s = cur(), nets = {};
    s.nets.forEach(function (n, i) { nets[n.name] = i; });
    while (svg.firstChild) svg.removeChild(svg.firstChild);
    svg.setAttribute("width", W * S + 1);
    svg.setAttribute("height", H * S + 1);
    svg.setAttribute("viewBox", "-0.5 -0.5 " + (W * S + 1) + " " + (H * S + 1));
    svg.setAttribute("data-subproblem", s.index);
    var g = el("g", {}, svg);
    for (var x = 0; x <= W; x++) el("line", { "class": "gridline", x1: x * S, y1: 0, x2: x * S, y2: H * S }, g);
    for (var y = 0; y <= H; y++) el("line", { "class": "gridline", x1: 0, y1: y * S, x2: W * S, y2: y * S }, g);
    s.blocks.forEach(function (b) {
      var p = px([b[0], b[3]]);
      var r = el("rect", { "class": "block", x: p[0], y: p[1], width: (b[2] - b[0] + 1) * S,
        height: (b[3] - b[1] + 1) * S }, svg);
      r.addEventListener("mouseenter", function () {
        info.textContent = "blockage " + (b[4] || "") + "\ncells " + fmt([b[0], b[1]]) + " to " + fmt([b[2], b[3]]);
      });
      if (b[4]) { var l = el("text", { "class": "blocklabel", x: p[0] + 3, y: p[1] + 11 }, svg); l.textContent = b[4]; }
    });
    s.nets.forEach(function (n, i) {
      var c = colour(i, s.nets.length), p = px(n.sink);
      var r = el("rect", { "class": "sink", x: p[0] + 2, y: p[1] + 2, width: S - 4, height: S - 4, stroke: c }, svg);
      r.addEventListener("mouseenter", function () {
        info.textContent = "sink of net " + n.name + (n.sink_name ? " (" + n.sink_name + ")" : "") + " at " + fmt(n.sink);
      });
      n.sources.forEach(function (src, j) {
        var q = centre(src);
        var o = el("circle", { "class": "source", cx: q[0], cy: q[1], r: S * 0.42, stroke: c }, svg);
        o.addEventListener("mouseenter", function () {
          info.textContent = "source of net " + n.name + (n.source_names[j] ? " (" + n.source_names[j] + ")" : "") + " at " + fmt(src);
        });
      });
      if (S >= 16) { var t = el("text", { "class": "pinlabel", x: p[0] + 3, y: p[1] + S - 4 }, svg); t.textContent = n.name; }
    });
    var trails = el("g", { id: "trails-layer" }, svg);
    var zg = el("g", { id: "zones-layer" }, svg);
    var dg = el("g", { id: "droplets" }, svg);
    drops = []; zones = [];
    s.droplets.forEach(function (d, i) {
      var c = colour(nets[d.net] || 0, s.nets.length);
      el("polyline", { "class": "trail", stroke: c, points: d.route.map(function (q) { return centre(q).join(","); }).join(" ") }, trails);
      zones.push(el("rect", { "class": "zone", width: 3 * S, height: 3 * S, fill: c, stroke: c }, zg));
      var e = el("circle", { "class": "droplet", id: "droplet-" + i, r: S * 0.34, fill: c,
        "data-net": d.net, "data-label": d.label, "data-arrival": d.arrival }, dg);
      var tip = el("title", {}, e);
      e.addEventListener("mouseenter", function () { hover(i); });
      drops.push({ d: d, e: e, tip: tip });
    });
    var msg = s.missing ? "subproblem not in the solution" : s.routed ? "" : "not routed: " + s.reason;
    document.getElementById("msg").textContent = msg;
    document.getElementById("viol").textContent = s.violations.length ?
      s.violations.length + " violation(s):\n" + s.violations.slice(0, 12).map(function (v) {
        return (v.cycle === null ? "" : "cycle " + v.cycle + ": ") + v.rule + ": " + v.message;
      }).join("\n") : "";
    slider.max = s.tmax;
    showZones();
    showTrails();
  }

  function hover(i) {
    var x = drops[i], d = x.d, p = at(d, state.t);
    info.textContent = "net " + d.net + "  (droplet " + d.label + ")\nat " + fmt(p) + " in cycle " + state.t +
      "\nsource " + fmt(d.source) + ", sink " + fmt(d.sink) + "\narrival cycle " + d.arrival +
      (state.t >= d.arrival ? " (arrived)" : "");
  }

  function update() {
    var s = cur(), t = state.t, bad = {};
    s.violations.forEach(function (v) { if (v.cycle === t) v.droplets.forEach(function (l) { bad[l] = true; }); });
    drops.forEach(function (x, i) {
      var p = at(x.d, t), c = centre(p);
      x.e.setAttribute("cx", c[0]); x.e.setAttribute("cy", c[1]);
      x.e.setAttribute("data-x", p[0]); x.e.setAttribute("data-y", p[1]);
      x.e.setAttribute("class", "droplet" + (t >= x.d.arrival ? " arrived" : "") + (bad[x.d.label] ? " bad" : ""));
      x.tip.textContent = "net " + x.d.net + " at " + fmt(p) + ", arrival " + x.d.arrival;
      var z = px([p[0] - 1, p[1] + 1]);
      zones[i].setAttribute("x", z[0]); zones[i].setAttribute("y", z[1]);
    });
    slider.value = t;
    svg.setAttribute("data-cycle", t);
    document.getElementById("cycle").textContent = "cycle " + t + " / " + s.tmax;
    var h = "#sub=" + s.index + "&t=" + t;
    if (location.hash !== h) { try { history.replaceState(null, "", h); } catch (e) { /* file: URL in some browsers */ } }
  }

  function showZones() {
    var on = document.getElementById("zones").checked;
    document.getElementById("zones-layer").setAttribute("class", on ? "" : "hidden");
  }
  function showTrails() {
    var on = document.getElementById("trails").checked;
    document.getElementById("trails-layer").setAttribute("class", on ? "" : "hidden");
  }
  function go(t) { state.t = Math.max(0, Math.min(cur().tmax, t)); update(); }
  function pick(k) {
    state.k = Math.max(0, Math.min(D.subproblems.length - 1, k));
    subSel.value = state.k;
    stop();
    build();
    go(Math.min(state.t, cur().tmax));
  }
  function stop() {
    state.playing = false;
    if (state.timer) clearInterval(state.timer);
    state.timer = null;
    document.getElementById("play").textContent = "play";
  }
  function play() {
    if (state.playing) { stop(); return; }
    if (state.t >= cur().tmax) go(0);
    state.playing = true;
    document.getElementById("play").textContent = "pause";
    var fps = Number(document.getElementById("speed").value);
    state.timer = setInterval(function () {
      if (state.t >= cur().tmax) { stop(); return; }
      go(state.t + 1);
    }, 1000 / fps);
  }

  function fromHash() {
    var m = {}, parts = location.hash.replace(/^#/, "").split("&");
    parts.forEach(function (p) { var kv = p.split("="); if (kv.length === 2) m[kv[0]] = kv[1]; });
    var k = 0;
    if (m.sub !== undefined) {
      D.subproblems.forEach(function (s, i) { if (String(s.index) === m.sub) k = i; });
    }
    state.t = m.t !== undefined ? (parseInt(m.t, 10) || 0) : 0;
    pick(k);
  }

  subSel.addEventListener("change", function () { pick(Number(subSel.value)); });
  slider.addEventListener("input", function () { stop(); go(Number(slider.value)); });
  document.getElementById("prev").addEventListener("click", function () { stop(); go(state.t - 1); });
  document.getElementById("next").addEventListener("click", function () { stop(); go(state.t + 1); });
  document.getElementById("play").addEventListener("click", play);
  document.getElementById("zones").addEventListener("change", showZones);
  document.getElementById("trails").addEventListener("change", showTrails);
  document.getElementById("speed").addEventListener("change", function () { if (state.playing) { stop(); play(); } });
  window.addEventListener("hashchange", fromHash);
  document.addEventListener("keydown", function (ev) {
    if (ev.target && ev.target.tagName === "SELECT") return;
    var k = ev.key;
    if (k === "ArrowRight") { stop(); go(state.t + 1); }
    else if (k === "ArrowLeft") { stop(); go(state.t - 1); }
    else if (k === "Home") { stop(); go(0); }
    else if (k === "End") { stop(); go(cur().tmax); }
    else if (k === " ") { play(); }
    else if (k === "z" || k === "Z") { var z = document.getElementById("zones"); z.checked = !z.checked; showZones(); }
    else if (k === "PageDown") { pick(state.k + 1); }
    else if (k === "PageUp") { pick(state.k - 1); }
    else return;
    ev.preventDefault();
  });
  fromHash();
})();
"""
