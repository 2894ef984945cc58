// The page `rfdi console` serves: HTML, CSS and script in one, no file or network beyond the
// console itself. It reads /events (server-sent events, webconsole.cc) and posts to /ack.
#pragma once

namespace rfdi {

inline constexpr const char* kWebConsolePage = R"rfdi(<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>rfdi console</title>
<link rel="icon" href="data:,">
<style>
  body { font: 14px/1.4 system-ui, sans-serif; margin: 1em; color: #222; }
  h1 { font-size: 18px; margin: 0 0 .5em; }
  h2 { font-size: 15px; margin: 1em 0 .3em; }
  #conn { font-weight: bold; }
  #conn.live { color: #1a7f37; } #conn.down { color: #c00; }
  #warning { background: #fdd; color: #900; padding: .4em; font-weight: bold; display: none; }
  .grid { display: grid; grid-template-columns: 1fr 1fr; gap: 1em; }
  table { border-collapse: collapse; } td, th { padding: 2px 8px; text-align: left; }
  tr.lost td { color: #c00; font-weight: bold; } tr.ended td { color: #777; }
  canvas { border: 1px solid #ccc; width: 100%; height: 160px; }
  #alerts { list-style: none; padding: 0; } #alerts li { border-left: 4px solid #999; padding: 2px 8px; margin: 4px 0; }
  #alerts li.critical { border-color: #c00; } #alerts li.warning { border-color: #d80; } #alerts li.info { border-color: #38c; }
  .ackstate { color: #555; margin-left: .5em; } .legend span { margin-right: 1em; }
</style>
</head>
<body>
<h1>rfdi console <span id="where"></span> — <span id="conn" class="down">connecting</span></h1>
<div id="warning"></div>
<div class="grid">
  <div>
    <h2>Services</h2>
    <table><thead><tr><th>service</th><th>state</th><th>last step</th><th>misses</th><th>status</th></tr></thead>
      <tbody id="services"></tbody></table>
    <h2>Diagnosis</h2><div id="diagnoses">none yet</div>
    <h2>Response in force</h2><div id="response">none</div>
  </div>
  <div>
    <h2>Joint positions (rad), last 10 s — step <span id="last-step">-</span></h2>
    <canvas id="plot-q" width="600" height="160"></canvas>
    <div class="legend" id="legend-q"></div>
    <h2>Residuals |ε| (N·m) against their thresholds μ</h2>
    <div id="residual-plots"></div>
  </div>
</div>
<h2>Alerts</h2>
<div>Acknowledge as <input id="who" value="operator" size="12"></div>
<ul id="alerts"></ul>
<script>
"use strict";
const colors = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f"];
const span = 10.0;  // seconds shown
const q = [], eps = [];  // [{t, v: [...]}], [{t, eps: [...], mu: [...]}]
window.rfdiStats = { states: 0, residuals: 0, lastK: -1, alerts: 0 };
const $ = (id) => document.getElementById(id);
function text(el, s) { el.textContent = s; return el; }
function make(tag, cls, s) { const e = document.createElement(tag); if (cls) e.className = cls; if (s !== undefined) e.textContent = s; return e; }

function trim(a, t) { while (a.length && a[0].t < t - span) a.shift(); }
function plot(canvas, series, n, pick, thresholds) {
  const g = canvas.getContext("2d"), w = canvas.width, h = canvas.height;
  g.clearRect(0, 0, w, h);
  if (!series.length) return;
  const t1 = series[series.length - 1].t, t0 = t1 - span;
  let lo = Infinity, hi = -Infinity;
  for (const s of series) for (let i = 0; i < n; ++i) { const v = pick(s, i); lo = Math.min(lo, v); hi = Math.max(hi, v); }
  if (thresholds) for (const m of thresholds) { hi = Math.max(hi, m * 1.2); lo = Math.min(lo, 0); }
  if (!(hi > lo)) { hi = lo + 1; }
  const x = (t) => (t - t0) / span * w, y = (v) => h - 4 - (v - lo) / (hi - lo) * (h - 8);
  for (let i = 0; i < n; ++i) {
    g.strokeStyle = colors[i % colors.length]; g.lineWidth = 1.5; g.beginPath();
    series.forEach((s, j) => { const px = x(s.t), py = y(pick(s, i)); j ? g.lineTo(px, py) : g.moveTo(px, py); });
    g.stroke();
  }
  if (thresholds) {
    g.setLineDash([6, 4]); g.strokeStyle = "#000";
    for (const m of thresholds) { g.beginPath(); g.moveTo(0, y(m)); g.lineTo(w, y(m)); g.stroke(); }
    g.setLineDash([]);
  }
  g.fillStyle = "#555"; g.fillText(hi.toPrecision(3), 2, 10); g.fillText(lo.toPrecision(3), 2, h - 2);
}

let pending = false;
function redraw() {
  if (pending) return;
  pending = true;
  requestAnimationFrame(() => {
    pending = false;
    const n = q.length ? q[q.length - 1].v.length : 0;
    plot($("plot-q"), q, n, (s, i) => s.v[i]);
    eps.length && eps[eps.length - 1].eps.forEach((_, i) => {
      const c = ensureResidualCanvas(i);
      plot(c, eps, 1, (s) => Math.abs(s.eps[i]), [eps[eps.length - 1].mu[i]]);
    });
  });
}
function ensureResidualCanvas(i) {
  let c = $("plot-eps-" + (i + 1));
  if (!c) {
    const box = $("residual-plots");
    box.appendChild(make("div", "", "joint " + (i + 1) + " (dashed: μ)"));
    c = make("canvas"); c.id = "plot-eps-" + (i + 1); c.width = 600; c.height = 120; box.appendChild(c);
  }
  return c;
}

function onState(d) {
  window.rfdiStats.states++; window.rfdiStats.lastK = d.k;
  text($("last-step"), d.k);
  q.push({ t: d.t, v: d.q }); trim(q, d.t);
  const legend = $("legend-q");
  if (!legend.childElementCount) d.q.forEach((_, i) => { const s = make("span", "", "q" + (i + 1)); s.style.color = colors[i % colors.length]; legend.appendChild(s); });
  redraw();
}
function onResidual(d) {
  window.rfdiStats.residuals++;
  eps.push({ t: d.t, eps: d.eps, mu: d.mu });
  trim(eps, d.t);
  redraw();
}
const diagnoses = {};
function onDiagnosis(d) {
  diagnoses[d.joint] = d;
  const box = $("diagnoses"); box.textContent = "";
  for (const j of Object.keys(diagnoses).sort()) {
    const x = diagnoses[j];
    const cand = Object.entries(x.candidates).map(([c, p]) => c + " " + p.toFixed(2)).join(", ");
    const div = make("div", "diagnosis", "joint " + j + ": " + x["class"] + (x.committed ? " (committed)" : " (tentative)") +
                     (cand ? " — candidates: " + cand : "") + " at t = " + x.t.toFixed(3) + " s");
    div.dataset.joint = j; div.dataset.class = x["class"];
    box.appendChild(div);
  }
}
function onAccommodation(d) {
  const parts = d.joints.map((a, i) => "joint " + (i + 1) + ": " + a +
                            (a === "probe" ? " " + d.probe_torque[i].toFixed(3) + " N·m" : ""));
  if (d.stop) parts.push("stop");
  if (d.time_scale < 1) parts.push("time scale " + d.time_scale);
  text($("response"), "#" + d.seq + " from step " + d.apply_step + " — " + parts.join(", ") + (d.reason ? " (" + d.reason + ")" : ""));
}
function ackState(li, a) {
  const s = li.querySelector(".ackstate");
  if (a.acknowledged) { text(s, "acknowledged by " + a.acknowledged_by); li.classList.add("acked"); const b = li.querySelector("button"); if (b) b.remove(); }
  else if (!li.classList.contains("sent")) text(s, "unacknowledged");
}
function onAlert(a) {
  let li = document.querySelector('#alerts li[data-id="' + a.id + '"]');
  if (!li) {
    window.rfdiStats.alerts++;
    li = make("li", a.severity); li.dataset.id = a.id;
    li.appendChild(make("span", "head", "#" + a.id + " " + a.severity + " t = " + a.t.toFixed(3) + " s " +
                        (a.joint ? "joint " + a.joint : "arm") + " [" + a.source + "] "));
    li.appendChild(make("span", "text", a.text));
    if (!a.acknowledged) {
      const b = make("button", "ack", "Acknowledge");
      b.onclick = () => acknowledge(a.id, li);
      li.appendChild(b);
    }
    li.appendChild(make("span", "ackstate", ""));
    $("alerts").prepend(li);
  }
  ackState(li, a);
}
async function acknowledge(id, li) {
  const s = li.querySelector(".ackstate");
  li.classList.add("sent"); text(s, "sent, waiting for the supervisor");
  try {
    const r = await fetch("/ack", { method: "POST", headers: { "Content-Type": "application/json" },
                                    body: JSON.stringify({ id: id, who: $("who").value }) });
    if (r.status !== 202) { li.classList.remove("sent"); text(s, "not sent: " + (await r.json()).error); }
  } catch (e) { li.classList.remove("sent"); text(s, "not sent: " + e); }
}
function onServices(d) {
  const body = $("services"); body.textContent = "";
  const lost = [];
  for (const s of d.services) {
    const tr = make("tr", s.ended ? "ended" : (s.alive ? "alive" : "lost"));
    tr.dataset.service = s.name;
    for (const v of [s.name, s.state, s.last_step, s.deadline_misses, s.ended ? "ended" : (s.alive ? "alive" : "LOST (silent " + s.age_s.toFixed(1) + " s)")])
      tr.appendChild(make("td", "", String(v)));
    body.appendChild(tr);
    if (!s.alive && !s.ended) lost.push(s.name);
  }
  const w = $("warning");
  w.style.display = lost.length ? "block" : "none";
  text(w, lost.length ? "Not answering: " + lost.join(", ") : "");
}

const es = new EventSource("/events");
es.onopen = () => { text($("conn"), "live").className = "live"; };
es.onerror = () => { text($("conn"), "disconnected, retrying").className = "down"; };
const on = (name, f) => es.addEventListener(name, (e) => f(JSON.parse(e.data)));
on("hello", (d) => text($("where"), "(domain " + d.domain + ")"));
on("state", onState);
on("residual", onResidual);
on("diagnosis", onDiagnosis);
on("accommodation", onAccommodation);
on("alert", onAlert);
on("services", onServices);
</script>
</body>
</html>
)rfdi";

}  // namespace rfdi
