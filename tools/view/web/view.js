// The live view's page: strip charts of the controller's telemetry and a status panel, fed by
// Server-Sent Events from excavator_view (live) or by a loaded log (scrubbed with the slider).
// window.viewTest holds what the page shows, for the browser tests (tests/view).
"use strict";

const view = {
  info: null,
  col: {},            // column name -> index in a sample row
  live: [],           // the bus: the last history_s seconds
  log: [],            // a loaded log, whole
  get rows() { return this.mode === "live" ? this.live : this.log; },
  mode: "live",       // "live" or "log"
  logStatus: null,
  dirty: false,
  charts: {},
};
window.viewTest = { samples: 0, events: 0, last: null, faultShownAt: null, faultShownCycle: null, redraws: 0,
                    ended: false, signals: null };

const NO_BOUND = 0.655;  // CTRL_TELEMETRY sends "no bound" at its maximum, 0.65535

function $(id) { return document.getElementById(id); }

function makeChart(id, title, labels, unit) {
  const init = [[0].concat(labels.slice(1).map(() => null))];
  return new Dygraph($(id), init, {
    title: title, labels: labels, ylabel: unit, xlabel: "t (s)", legend: "always", labelsSeparateLines: false,
    connectSeparatedPoints: false, drawPoints: false, strokeWidth: 1.2, animatedZooms: false, axisLabelWidth: 60,
    colors: labels.length === 4 && labels[2].startsWith("+") ? ["#1f5fbf", "#c33", "#c33"] : ["#1f5fbf", "#2a2", "#d80"],
  });
}

function setupCharts() {
  view.charts.epsN = makeChart("chart-eps-n", "normal error eps_n and +-b_n", ["t", "eps_n", "+b_n", "-b_n"], "mm");
  view.charts.epsT = makeChart("chart-eps-t", "tangential error eps_t and +-b_t", ["t", "eps_t", "+b_t", "-b_t"], "mm");
  view.charts.epsPhi = makeChart("chart-eps-phi", "orientation error eps_phi and +-b_phi", ["t", "eps_phi", "+b_phi", "-b_phi"], "mrad");
  view.charts.spool = makeChart("chart-spool", "spool commands", ["t", "boom", "arm", "bucket"], "-1..1");
  view.charts.dhat = makeChart("chart-dhat", "disturbance estimates d_hat", ["t", "boom", "arm", "bucket"], "rad/s^2");
}

// The rows the charts show: live, all of them; a log, the history window ending at the slider.
function shownRows() {
  if (view.mode === "live") return view.rows;
  const end = Number($("scrub-pos").value);
  if (!view.rows.length) return [];
  const tEnd = view.rows[end][view.col.t_s];
  let start = end;
  while (start > 0 && view.rows[start - 1][view.col.t_s] >= tEnd - view.info.history_s) start--;
  return view.rows.slice(start, end + 1);
}

function band(b, k) { return b >= NO_BOUND ? null : k * b; }

function redraw() {
  view.dirty = false;
  const rows = shownRows();
  if (!rows.length) return;
  const c = view.col;
  const err = (e, b, k) => rows.map(r => [r[c.t_s], k * r[c[e]], band(r[c[b]], k), band(r[c[b]], -k)]);
  view.charts.epsN.updateOptions({ file: err("eps_n_m", "b_n_m", 1000) });
  view.charts.epsT.updateOptions({ file: err("eps_t_m", "b_t_m", 1000) });
  view.charts.epsPhi.updateOptions({ file: err("eps_phi_rad", "b_phi_rad", 1000) });
  view.charts.spool.updateOptions({ file: rows.map(r => [r[c.t_s], r[c.spool1], r[c.spool2], r[c.spool3]]) });
  view.charts.dhat.updateOptions({
    file: rows.map(r => [r[c.t_s], r[c.d1_hat_rad_s2], r[c.d2_hat_rad_s2], r[c.d3_hat_rad_s2]]) });
  drawXY(rows);
  const last = rows[rows.length - 1];
  showLast(last);
  window.viewTest.redraws++;
}

function drawXY(rows) {
  const cv = $("xy"), g = cv.getContext("2d"), c = view.col;
  g.clearRect(0, 0, cv.width, cv.height);
  let x0 = Infinity, x1 = -Infinity, y0 = Infinity, y1 = -Infinity;
  for (const r of rows)
    for (const [x, y] of [[r[c.tip_x_m], r[c.tip_y_m]], [r[c.ref_x_m], r[c.ref_y_m]]]) {
      x0 = Math.min(x0, x); x1 = Math.max(x1, x); y0 = Math.min(y0, y); y1 = Math.max(y1, y);
    }
  const span = Math.max(x1 - x0, y1 - y0, 0.02) * 1.1, cx = (x0 + x1) / 2, cy = (y0 + y1) / 2;
  const s = Math.min(cv.width, cv.height) / span;
  const px = x => cv.width / 2 + (x - cx) * s, py = y => cv.height / 2 - (y - cy) * s;
  const path = (kx, ky, color, width) => {
    g.strokeStyle = color; g.lineWidth = width; g.beginPath();
    rows.forEach((r, i) => (i ? g.lineTo : g.moveTo).call(g, px(r[c[kx]]), py(r[c[ky]])));
    g.stroke();
  };
  path("ref_x_m", "ref_y_m", "#999", 3);
  path("tip_x_m", "tip_y_m", "#1f5fbf", 1.5);
  g.fillStyle = "#333"; g.font = "11px sans-serif";
  g.fillText(`x ${x0.toFixed(3)}..${x1.toFixed(3)} m, y ${y0.toFixed(3)}..${y1.toFixed(3)} m; grey: reference, blue: tip`, 6, cv.height - 6);
}

function showLast(r) {
  const c = view.col;
  const obj = {};
  view.info.columns.forEach((name, i) => { obj[name] = r[i]; });
  window.viewTest.last = obj;
  $("last-cycle").textContent = r[c.cycle];
  $("last-eps").textContent = `${(1000 * r[c.eps_n_m]).toFixed(3)} / ${(1000 * r[c.eps_t_m]).toFixed(3)}`;
  $("last-eps-phi").textContent = (1000 * r[c.eps_phi_rad]).toFixed(3);
  $("last-spool").textContent = [r[c.spool1], r[c.spool2], r[c.spool3]].map(x => x.toFixed(4)).join(" ");
  if (view.mode === "log") {
    const modes = ["init", "ready", "armed", "safe"];
    $("scrub-time").textContent = `t = ${r[c.t_s].toFixed(3)} s, cycle ${r[c.cycle]}, mode ${modes[r[c.mode]] || "?"}`;
  }
}

function table(id, obj, fmt) {
  const t = $(id);
  t.innerHTML = "";
  for (const [k, v] of Object.entries(obj || {})) {
    const tr = t.insertRow();
    tr.insertCell().textContent = k;
    tr.insertCell().textContent = fmt ? fmt(v) : v;
  }
}

function showStatus(st) {
  const ctl = st.controller;
  if (ctl) {
    $("st-mode").textContent = ctl.mode;
    $("st-mode").className = "mode " + ctl.mode;
    $("st-cycle").textContent = ctl.cycle;
    $("st-first-fault").textContent = ctl.first_fault || "none";
    $("st-fault-cycle").textContent = ctl.first_fault ? ctl.fault_cycle : "-";
    $("st-faults").textContent = ctl.faults.length ? ctl.faults.join(", ") : "none";
    $("st-missed").textContent = ctl.missed_periods;
    if (ctl.first_fault && window.viewTest.faultShownAt === null) {
      window.viewTest.faultShownAt = Date.now();
      window.viewTest.faultShownCycle = ctl.fault_cycle;
      window.viewTest.faultShownName = ctl.first_fault;
    }
    if (!ctl.first_fault) window.viewTest.faultShownAt = null;
  }
  // A lockstep run is faster than real time: the load it would be at 1 kHz in brackets.
  $("st-busload").textContent = (100 * st.bus_load).toFixed(2) + " %" +
    (st.speed > 1.05 ? ` (at ${st.speed.toFixed(1)}x real time; ${(100 * st.bus_load / st.speed).toFixed(2)} % at 1x)` : "");
  $("st-driver").textContent = st.valve_driver_faults === undefined ? "-" : "0x" + st.valve_driver_faults.toString(16);
  table("rejects", st.controller_rejects);
  table("refused", st.view_refused);
  table("rates", st.rates_hz, v => v.toFixed(1));
}

// Every message's latest signals (api/signals; live, in every 20th event): a head row per
// message, then a row per signal.
function showSignals(list) {
  window.viewTest.signals = list;
  const t = $("signals");
  t.innerHTML = "";
  for (const m of list) {
    const th = document.createElement("th");
    th.colSpan = 2;
    th.textContent = `${m.message} ${m.id}: ${m.frames} frame${m.frames === 1 ? "" : "s"}, the last at ${m.t_s.toFixed(3)} s`;
    t.insertRow().appendChild(th);
    for (const [name, value] of m.signals) {
      const tr = t.insertRow();
      tr.insertCell().textContent = name;
      tr.insertCell().textContent = value;
    }
  }
}

function schedule() {
  if (view.dirty) return;
  view.dirty = true;
  requestAnimationFrame(redraw);
}

function startLive() {
  view.mode = "live";
  $("scrub").hidden = true;
  schedule();
  if (view.events) return;
  const es = view.events = new EventSource("events");
  const onData = ev => {
    const msg = JSON.parse(ev.data);
    window.viewTest.events++;
    const t = view.col.t_s, rows = view.live;
    for (const r of msg.samples) {
      if (rows.length && r[view.col.cycle] < rows[rows.length - 1][view.col.cycle]) rows.length = 0;  // a new run
      rows.push(r);
    }
    window.viewTest.samples += msg.samples.length;
    if (rows.length) {
      const tEnd = rows[rows.length - 1][t];
      let drop = 0;
      while (drop < rows.length && rows[drop][t] < tEnd - view.info.history_s) drop++;
      if (drop) rows.splice(0, drop);
    }
    if (view.mode !== "live") return;
    showStatus(msg.status);
    if (msg.signals) showSignals(msg.signals);
    if (msg.samples.length) schedule();
  };
  es.onmessage = onData;
  // The view's last event: it has stopped (its run ended), so there is nothing to retry.
  es.addEventListener("end", ev => {
    es.close();
    onData(ev);
    window.viewTest.ended = true;
    $("source").textContent = "live: " + view.info.bus + " (the view has stopped; the page keeps what it received)";
  });
  es.onerror = () => { $("source").textContent = "live: " + view.info.bus + " (connection lost, retrying)"; };
  es.onopen = () => { $("source").textContent = "live: " + view.info.bus; };
}

async function startLog() {
  view.mode = "log";
  const [rows, st, sig] = await Promise.all([fetch("api/samples?source=log").then(r => r.json()),
                                             fetch("api/status?source=log").then(r => r.json()),
                                             fetch("api/signals?source=log").then(r => r.json())]);
  view.log = rows;
  const info = await fetch("api/info").then(r => r.json());
  $("source").textContent = `log: ${info.log.name}, ${info.log.frames} frames, ${rows.length} samples` +
    (info.log.refused_lines ? `, ${info.log.refused_lines} lines refused` : "");
  $("scrub").hidden = !!view.info.charts_off;  // no samples to scrub through
  $("back-live").hidden = info.source !== "live";
  const pos = $("scrub-pos");
  pos.max = Math.max(0, rows.length - 1);
  pos.value = pos.max;
  showStatus(st);
  showSignals(sig);
  schedule();
}

async function main() {
  view.info = await fetch("api/info").then(r => r.json());
  view.info.columns.forEach((name, i) => { view.col[name] = i; });
  $("readonly").hidden = !view.info.read_only;
  $("open-log").hidden = view.info.read_only;
  // A DBC that is not the controller's frame map: its signals only.
  const off = view.info.charts_off;
  $("charts").hidden = $("controller-panel").hidden = !!off;
  $("charts-off").hidden = !off;
  if (off) $("charts-off").textContent = `This DBC is not the controller's frame map (${off}): no charts, ` +
    "no controller status; every message's latest signals are below.";
  setupCharts();
  $("scrub-pos").addEventListener("input", schedule);
  $("back-live").addEventListener("click", startLive);
  $("log-file").addEventListener("change", async ev => {
    const file = ev.target.files[0];
    if (!file) return;
    const r = await fetch("api/log?name=" + encodeURIComponent(file.name), { method: "POST", body: file });
    if (!r.ok) { alert(await r.text()); return; }
    startLog();
  });
  if (view.info.source === "live") startLive(); else startLog();
}

main();
