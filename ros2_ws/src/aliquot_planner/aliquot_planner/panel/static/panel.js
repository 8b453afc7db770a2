// Operator panel: renders the snapshots the server pushes on /ws, draws both views, sends the buttons.
"use strict";
const ROBOTS = ["delta", "aubo"];
const COLORS = { delta: "#1e88e5", aubo: "#fb8c00", payload: "#43a047" };
// What the page has shown, for a test or a person debugging: every robot state change with its time.
window.panel = { messages: 0, changes: [], last: null, scene: null };

function $(id) { return document.getElementById(id); }
function fmt(x, nd = 3) { return (x === null || x === undefined) ? "-" : Number(x).toFixed(nd); }
function vec(v) { return v ? "[" + v.map(x => fmt(x)).join(", ") + "]" : "-"; }
function setText(id, text, cls) {
  const el = $(id);
  if (el.textContent !== text) el.textContent = text;
  if (cls !== undefined) el.className = cls;
}

function renderRobot(r, st) {
  if (!st) {
    setText(r + "-state", "no status", "state s-FAULT");
    setText(r + "-fault", "driver not heard");
    return;
  }
  setText(r + "-state", st.state, "state s-" + st.state);
  setText(r + "-fault", st.fault ? "FAULT: " + st.fault : "");
  setText(r + "-enabled", (st.enabled ? "enabled" : "disabled") + " / " + (st.connected ? "connected" : "NO LINK"));
  setText(r + "-scenario", (st.scenario || "none") + (r === "aubo" ? " / " + (st.carrying || "nothing") : ""));
  setText(r + "-holder", st.holder || "nobody (no lease)");
  setText(r + "-pose", vec(st.pose_m));
  setText(r + "-last", st.last_command ? st.last_result + (st.last_reason ? ": " + st.last_reason : "") : "-");
}

function render(s) {
  const prev = window.panel.last;
  for (const r of ROBOTS) {
    const st = s.robots[r];
    renderRobot(r, st);
    const before = prev && prev.robots[r];
    if (st && (!before || before.state !== st.state || before.last_result !== st.last_result
               || before.last_command !== st.last_command)) {
      window.panel.changes.push({ robot: r, state: st.state, last_result: st.last_result,
                                  stamp_s: st.stamp_s, shown_s: Date.now() / 1000 });
    }
  }
  const sc = s.scenario, active = activeScenario(s);
  const carrying = s.robots.aubo ? s.robots.aubo.carrying : (sc ? sc.aubo_carrying : null);
  setText("scenario", active ? active + (carrying ? " (AUBO carries " + carrying + ")" : "") : "none");
  setText("scenario-reason", sc && sc.scenario === active ? sc.reason : (active ? "as the drivers report it" : ""));
  const p = s.plan;
  setText("plan-mode", p ? p.tube_id + " / " + p.mode : "no plan");
  setText("plan-point", p ? vec(p.point_m) : "-");
  setText("plan-delay", p ? fmt(p.predicted_delay_s, 2) + " s" : "-");
  setText("plan-saved", p ? fmt(p.saved_s, 2) + " s" : "-");
  setText("plan-reason", p ? (p.reason || ("step " + p.step)) : "-");
  const q = s.sequencer;
  setText("seq-state", q ? q.state + (q.error ? ": " + q.error : "") : "sequencer not heard",
          "big s-" + (q ? q.state : "FAULT"));
  setText("cycle-now", s.cycle ? "tube " + s.cycle.tube + ": " + s.cycle.last_mark
          : (q ? "strategy " + q.strategy + ", delay " + fmt(q.delay_s, 1) + " s" : ""));
  const rows = (q ? q.cycles.slice(-6) : []).map(c => "<tr><td>#" + c.tube + "</td><td>" + fmt(c.cycle_s, 2) + " s</td></tr>");
  const html = "<tr><th>tube</th><th>cycle time</th></tr>" + rows.join("");
  if ($("cycles").innerHTML !== html) $("cycles").innerHTML = html;
  const c = s.contacts;
  setText("contacts", c ? c.contacts + " contact(s), least gap " + (c.min_gap_m === null ? "-" : fmt(c.min_gap_m * 1000, 1) + " mm") : "monitor not heard",
          c && c.contacts ? "fault" : "");
  const rej = s.rejections.slice(-4).reverse().map(x => "<li>" + esc(x.node.split("/").pop()) + ": " + esc(x.reason) + "</li>").join("");
  if ($("rejections").innerHTML !== rej) $("rejections").innerHTML = rej;
  setText("updated", "updated " + new Date(s.stamp_s * 1000).toLocaleTimeString());
  draw("top", s);
  draw("side", s);
  window.panel.last = s;
  window.panel.messages += 1;
}

// The scenario in force: what both drivers report (they adopt it), else the last one published.
function activeScenario(s) {
  const d = s.robots.delta, a = s.robots.aubo;
  if (d && a && d.scenario && d.scenario === a.scenario) return d.scenario;
  if (d && a && (d.scenario || a.scenario)) return "delta " + (d.scenario || "none") + " / AUBO " + (a.scenario || "none");
  return s.scenario ? s.scenario.scenario : null;
}

function esc(t) { const d = document.createElement("div"); d.textContent = t; return d.innerHTML; }

// The box of every zone footprint of a view, 0.1 m wider on each side [m] (null when no zone is drawn).
function zoneBounds(sc, view) {
  const key = "_b_" + view;
  if (sc[key] !== undefined) return sc[key];
  let b = null;
  for (const z of Object.values(sc.zones || {})) {
    for (const [u0, v0, w, h] of z[view]) {
      b = b ? [Math.min(b[0], u0), Math.min(b[1], v0), Math.max(b[2], u0 + w), Math.max(b[3], v0 + h)]
            : [u0, v0, u0 + w, v0 + h];
    }
  }
  sc[key] = b ? [b[0] - 0.1, b[1] - 0.1, b[2] + 0.1, b[3] + 0.1] : null;
  return sc[key];
}

function draw(view, s) {
  const cv = $("view-" + view), g = cv.getContext("2d"), W = cv.width, H = cv.height;
  g.clearRect(0, 0, W, H);
  const sc = window.panel.scene;
  let b = sc ? zoneBounds(sc, view) : null;
  if (!b) {
    const pts = s.links.flatMap(l => l[view]);
    if (!pts.length) return;
    b = [Math.min(...pts.map(p => p[0])) - 0.2, Math.min(...pts.map(p => p[1])) - 0.2,
         Math.max(...pts.map(p => p[0])) + 0.2, Math.max(...pts.map(p => p[1])) + 0.2];
  }
  const k = Math.min(W / (b[2] - b[0]), H / (b[3] - b[1]));
  const ox = (W - k * (b[2] - b[0])) / 2, oy = (H - k * (b[3] - b[1])) / 2;
  const X = u => ox + k * (u - b[0]), Y = v => H - oy - k * (v - b[1]);
  function rects(name, fill) {
    const z = sc && sc.zones[name];
    if (!z) return;
    g.fillStyle = fill;
    for (const [u0, v0, w, h] of z[view]) g.fillRect(X(u0), Y(v0 + h), k * w, k * h);
  }
  rects("table", "rgba(176,190,197,0.8)");
  const active = activeScenario(s);
  if (active && sc && sc.scenario_zones[active]) {
    const [zin, zout] = sc.scenario_zones[active];
    rects(zin, "rgba(30,136,229,0.18)");
    rects(zout, "rgba(251,140,0,0.18)");
  }
  g.lineCap = "round";
  for (const l of s.links) {
    g.strokeStyle = COLORS[l.group] || "#555";
    g.globalAlpha = 0.85;
    g.lineWidth = Math.max(2, 2 * l.radius_m * k);
    const [a, c] = l[view];
    g.beginPath(); g.moveTo(X(a[0]), Y(a[1])); g.lineTo(X(c[0]), Y(c[1])); g.stroke();
  }
  g.globalAlpha = 1;
  const p = s.plan;
  if (p) {  // the meeting point
    const pt = view === "top" ? [p.point_m[0], p.point_m[1]] : [p.point_m[0], p.point_m[2]];
    g.strokeStyle = "#d81b60"; g.lineWidth = 2;
    g.beginPath(); g.arc(X(pt[0]), Y(pt[1]), 6, 0, 2 * Math.PI); g.stroke();
  }
}

async function command(action) {
  setText("result", action + " ...", "muted");
  try {
    const r = await fetch("/api/command", { method: "POST", headers: { "Content-Type": "application/json", "X-Aliquot-Panel": "1" },
                                            body: JSON.stringify({ action: action }) });
    const out = await r.json();
    setText("result", action + ": " + (out.ok ? "ok" : "FAILED") + ": " + out.message, out.ok ? "" : "fault");
  } catch (e) {
    setText("result", action + ": no answer from the panel (" + e + ")", "fault");
  }
}

function connect() {
  const ws = new WebSocket((location.protocol === "https:" ? "wss://" : "ws://") + location.host + "/ws");
  ws.onopen = () => setText("link", "live", "badge on");
  ws.onmessage = ev => render(JSON.parse(ev.data));
  ws.onclose = () => { setText("link", "disconnected", "badge off"); setTimeout(connect, 1000); };
}

document.querySelectorAll("#buttons button").forEach(b => b.addEventListener("click", () => command(b.dataset.action)));
fetch("/api/scene").then(r => r.json()).then(sc => {
  window.panel.scene = sc;
  if (sc.error) setText("zones-error", "zones not shown: " + sc.error);
}).finally(connect);
