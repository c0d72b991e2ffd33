// The operator's dashboard (docs/dashboard.md). Signs in once (the token is exchanged for a
// session cookie the page cannot read), then follows the server's live stream (/ws/ui):
// every 100 ms a frame with the server's view of its VPPs and its health, the grid
// process's samples since the last frame and new events. Plots keep the last 15 minutes;
// controls go over the same stream and show the server's acknowledgement. Everything comes
// from this server (its Content-Security-Policy says so); what the server sends is set as
// text, never as markup.
"use strict";

const kWindowS = 15 * 60;
// Redraws coalesced: plots at most four times a second and tables twice, whatever the stream's
// rate (the browser may share the machine with the simulation).
const kRedrawMs = 250;
const kTableMs = 500;
let lastTables = 0;

const grid = new Columns(kWindowS);    // the grid process's samples, in simulated time
const server = new Columns(kWindowS);  // the server's frames, on the grid's time when it has one
let role = "";
let ws = null;
let reconnectTimer = 0;
let redrawPending = false;
let lastRedraw = 0;
let plan = null;           // the MPC's latest plan (the grid sample's "mpc")
let controllerNow = "";
let nextId = 1;
const pending = new Map(); // control id -> what it asked
const charts = [];
let serverEvents = 0;      // the server's log entries shown
const knownVpps = new Set();
const saturated = new Set();
const rates = new Map();   // vpp -> {t, requests, grants, requestRate, grantRate}
const capacities = new Map();  // vpp -> its energy capacity (MWh), from the grid's samples
// The server's field description (/assets/fields.json), made from the code's field lists: the
// VPP report's fields, a VPP's as the server shows it, and the hub's counters. The columns
// and the VPP table are built from it, so a field the code adds shows without a change here.
let fields = {report: [], hub: [], counters: []};

const $ = (id) => document.getElementById(id);

function setStatus(text, kind) {
  $("status").textContent = text;
  $("status").className = "status " + (kind || "");
}

function fixed(x, digits) {
  return typeof x === "number" && Number.isFinite(x) ? x.toFixed(digits) : "-";
}

function windowS() { return Number($("window").value) || kWindowS; }

// ---- the stream --------------------------------------------------------------------------

function flattenGrid(s) {
  const v = {};
  v.f_coi_hz = s.f_coi_hz;
  for (const [a, x] of Object.entries(s.area || {})) {
    v["f_" + a + "_hz"] = x.f_hz;
    v["ace_" + a + "_mw"] = x.ace_mw;
    v["p_tie_" + a + "_mw"] = x.p_tie_mw;
  }
  for (const [g, p] of Object.entries(s.gen_p_mw || {})) v["gen_" + g + "_p_mw"] = p;
  for (const [name, x] of Object.entries(s.vpp || {})) addVppColumns(v, name, x, fields.report);
  return v;
}

// A VPP's values as columns vpp_<name>_<key>: `list` is the description's report fields (a
// grid sample's VPP) or its hub fields (the server's view of it).
function addVppColumns(v, name, x, list) {
  const p = "vpp_" + name + "_";
  for (const f of list) if (f.live !== false && f.key in x) v[p + f.key] = x[f.key];
  // The discharge limit plotted below zero, beside the charge limit above.
  if (typeof x.p_dis_max_mw === "number") v[p + "p_dis_limit_mw"] = -x.p_dis_max_mw;
}

function onGridSample(s) {
  if (!grid.push(s.t_s, flattenGrid(s))) return;
  controllerNow = s.controller || controllerNow;
  plan = s.mpc && s.mpc.active ? s.mpc : null;
  for (const [name, x] of Object.entries(s.vpp || {})) {
    ensureVppCharts(name);
    if (typeof x.e_capacity_mwh === "number") capacities.set(name, x.e_capacity_mwh);
    if (typeof x.first_saturation_s === "number" && !saturated.has(name)) {
      saturated.add(name);
      addEvent(`t = ${fixed(x.first_saturation_s, 1)} s: VPP ${name} saturated`, "refused");
    }
  }
}

function onServerView(f) {
  const t = grid.length ? grid.last : f.t_s;
  const v = {};
  for (const [name, h] of Object.entries(f.vpp || {})) {
    addVppColumns(v, name, h, fields.hub);
    const p = "vpp_" + name + "_";
    const r = updateRates(name, f.t_s, h.counters || {});
    v[p + "request_rate_per_s"] = r.requestRate;
    v[p + "grant_rate_per_s"] = r.grantRate;
    ensureVppCharts(name);
  }
  server.push(t, v);
  if (performance.now() - lastTables >= kTableMs) {
    lastTables = performance.now();
    showVppTable(f.vpp || {});
    showHealth(f.server || {}, f.vpp || {});
  }
}

// Requests and grants per second of server time, over windows of five seconds or more (the
// counters move at each decision period, two seconds in the paper's scenarios).
function updateRates(name, t, c) {
  const r = rates.get(name) || {t, requests: c.requests, grants: c.grants, requestRate: null,
                                 grantRate: null};
  if (t - r.t >= 5) {
    r.requestRate = (c.requests - r.requests) / (t - r.t);
    r.grantRate = (c.grants - r.grants) / (t - r.t);
    r.t = t; r.requests = c.requests; r.grants = c.grants;
  }
  rates.set(name, r);
  return r;
}

function onFrame(text) {
  let f;
  try { f = JSON.parse(text); } catch (e) { return; }
  if (f.type === "ui_hello") {
    setRole(f.role);
    // The server's log so far; after a reconnect only what came meanwhile (the page's own
    // entries stay).
    for (const e of (f.events || []).slice(serverEvents)) addServerEvent(e);
  } else if (f.type === "ui") {
    for (const s of f.grid || []) onGridSample(s);
    onServerView(f);
    for (const e of f.events || []) addServerEvent(e);
    $("controller").hidden = !controllerNow;
    $("controller").textContent = controllerNow ? "controller: " + controllerNow.toUpperCase() : "";
    setStatus("live", "live");
    scheduleRedraw();
  } else if (f.type === "ack") {
    onAck(f);
  }
}

function openStream() {
  clearTimeout(reconnectTimer);
  const scheme = location.protocol === "https:" ? "wss://" : "ws://";
  ws = new WebSocket(scheme + location.host + "/ws/ui");
  ws.onmessage = (e) => onFrame(e.data);
  ws.onclose = (e) => {
    ws = null;
    if (!role) return;
    const why = e.code === 1009 ? "a message over the server's 4 KB limit" : "code " + e.code;
    setStatus("stream closed by the server (" + why + "); reconnecting", "error");
    if (e.code === 1009) addEvent("the server closed the stream: " + why, "refused");
    reconnectTimer = setTimeout(checkSession, 1000);
  };
}

// ---- signing in --------------------------------------------------------------------------

function setRole(r) {
  role = r;
  const viewer = r !== "operator";
  $("readonly").hidden = !viewer;
  for (const el of $("controls").querySelectorAll("button, input, select")) el.disabled = viewer;
  $("signin").hidden = true;
  $("views").hidden = false;
  for (const id of ["signout", "export", "window-choice"]) $(id).hidden = false;
}

function signedOut(why) {
  role = "";
  if (ws) ws.close();
  $("signin").hidden = false;
  $("views").hidden = true;
  for (const id of ["signout", "export", "window-choice", "controller"]) $(id).hidden = true;
  $("signin-error").textContent = why || "";
  setStatus("signed out", why ? "error" : "");
}

async function loadFields() {
  const r = await fetch("/assets/fields.json", {cache: "no-store"});
  if (!r.ok) throw new Error("HTTP " + r.status + " for the field description");
  fields = await r.json();
}

async function checkSession() {
  try {
    if (!fields.report.length) await loadFields();
    const r = await fetch("/api/session", {cache: "no-store"});
    if (r.status === 401) return signedOut(role ? "the session expired: sign in again" : "");
    if (!r.ok) throw new Error("HTTP " + r.status);
    setRole((await r.json()).role);
    openStream();
  } catch (e) {
    setStatus("no answer from the server (" + e.message + ")", "error");
    reconnectTimer = setTimeout(checkSession, 2000);
  }
}

$("signin").addEventListener("submit", async (e) => {
  e.preventDefault();
  const field = $("token");
  const token = field.value.trim();
  field.value = "";
  if (!token) return;
  try {
    const r = await fetch("/api/session", {method: "POST", body: JSON.stringify({token}),
                                          headers: {"Content-Type": "application/json"}});
    const body = await r.json().catch(() => ({}));
    if (!r.ok) return signedOut(body.error || "HTTP " + r.status);
    setRole(body.role);
    openStream();
  } catch (err) {
    signedOut("no answer from the server (" + err.message + ")");
  }
});

$("signout").addEventListener("click", async () => {
  await fetch("/api/session", {method: "DELETE"}).catch(() => {});
  signedOut("");
});

// ---- controls ----------------------------------------------------------------------------

function send(message, what) {
  if (!ws || ws.readyState !== WebSocket.OPEN) return showAck("not connected", true);
  const id = nextId++;
  pending.set(id, what);
  ws.send(JSON.stringify({...message, id}));
  showAck("sent: " + what, false);
}

function onAck(a) {
  const what = pending.get(a.id) || "a message";
  pending.delete(a.id);
  if (a.ok) {
    const where = a.forwarded_to ? `, forwarded to ${a.forwarded_to} grid process(es)` : "";
    showAck(`${what}: accepted by the server${where}`, false);
    addEvent(`${what}: accepted${where}`, "local");
  } else {
    showAck(`${what}: refused: ${a.why}`, true);
    addEvent(`${what}: refused by the server: ${a.why}`, "refused");
  }
}

function showAck(text, error) {
  $("ack").textContent = text;
  $("ack").className = "ack" + (error ? " error" : "");
}

// A number from an input, or undefined (the server refuses what is out of range, with why).
function numberOf(id) {
  const s = $(id).value.trim();
  return s === "" ? undefined : Number(s);
}

function control(command, what) { send({type: "control", command}, what); }

$("to-agc").addEventListener("click", () =>
  control({command: "controller", controller: "agc"}, "switch to AGC"));
$("to-mpc").addEventListener("click", () =>
  control({command: "controller", controller: "mpc"}, "switch to MPC"));
$("reference-form").addEventListener("submit", (e) => {
  e.preventDefault();
  const vpp = $("reference-vpp").value, p = numberOf("reference-mw");
  send({type: "reference", vpp, p_ref_mw: p}, `reference of ${vpp} to ${p} MW`);
});
$("load-form").addEventListener("submit", (e) => {
  e.preventDefault();
  const area = $("load-area").value, d = numberOf("load-mw");
  control({command: "load_step", area, delta_mw: d}, `load step of ${d} MW in ${area}`);
});
$("agc-form").addEventListener("submit", (e) => {
  e.preventDefault();
  const area = $("agc-area").value, ki = numberOf("agc-ki");
  control({command: "agc_gain", area, ki_per_s: ki}, `AGC gain of ${area} to ${ki} 1/s`);
});
$("mpc-form").addEventListener("submit", (e) => {
  e.preventDefault();
  const c = {command: "mpc", horizon_steps: numberOf("mpc-horizon"),
             throughput_cost_per_mw: numberOf("mpc-throughput"),
             soc_penalty_per_mwh: numberOf("mpc-soc")};
  const parts = Object.entries(c).filter(([k, v]) => k !== "command" && v !== undefined);
  control(c, "MPC tuning " + parts.map(([k, v]) => `${k} = ${v}`).join(", "));
});

// ---- tables and the event log ------------------------------------------------------------

function cell(tr, text, key) {
  const td = tr.insertCell();
  td.textContent = text;
  if (key) td.dataset.key = key;
}

function showVppTable(vpps) {
  const t = $("vpp-table");
  t.replaceChildren();
  const names = Object.keys(vpps);
  const head = t.insertRow();
  cell(head, "");
  for (const n of names) cell(head, n);
  const rows = fields.hub.map((f) => [f.unit ? `${f.doc} (${f.unit})` : f.doc, f.key,
                                      (h) => f.decimals ? fixed(h[f.key], f.decimals)
                                                        : String(h[f.key])]);
  rows.push(["requests (1/s)", "request_rate", (h, n) => fixed(rates.get(n).requestRate, 1)],
            ["grants (1/s)", "grant_rate", (h, n) => fixed(rates.get(n).grantRate, 1)]);
  for (const [label, key, f] of rows) {
    const tr = t.insertRow();
    cell(tr, label);
    for (const n of names) cell(tr, f(vpps[n], n), n + "." + key);
  }
  const select = $("reference-vpp");
  if (select.options.length !== names.length) {
    select.replaceChildren(...names.map((n) => new Option(n, n)));
  }
}

function showHealth(s, vpps) {
  const t = $("health");
  t.replaceChildren();
  const row = (label, value) => { const tr = t.insertRow(); cell(tr, label); cell(tr, value); };
  row("connections open", String(s.connections_open));
  row("frames", String(s.frames));
  row("rate-limited frames", String(s.rate_limited_frames));
  row("oversize closes", String(s.oversize_closes));
  row("HTTP errors", String(s.http_errors));
  row("dashboard streams", String(s.ui_streams));
  row("grid process", s.grid_connected ? "connected" : "not connected");
  for (const [name, h] of Object.entries(vpps)) {
    const c = h.counters || {};
    row(`${name}: decision p50 / p99 (ms)`, `${fixed(c.request_to_decision_p50_ms, 1)} / ` +
                                          `${fixed(c.request_to_decision_p99_ms, 1)}`);
    const errors = Object.entries(c.errors_by_code || {}).filter(([, n]) => n > 0);
    row(`${name}: errors by code`, errors.length ? errors.map(([k, n]) => `${k} ${n}`).join(", ")
                                                 : "none");
  }
}

function addEvent(text, kind) {
  const li = document.createElement("li");
  li.textContent = text;
  if (kind) li.className = kind;
  const list = $("events");
  list.prepend(li);
  while (list.children.length > 300) list.lastChild.remove();
}

function describe(e) {
  const t = `t = ${fixed(e.t_s, 1)} s: `;
  if (e.kind === "operator") {
    const verdict = e.applied ? "applied" : "refused: " + (e.why || "");
    return [t + "operator " + JSON.stringify(e.command) + " " + verdict,
            e.applied ? "" : "refused"];
  }
  if (e.kind === "agc_limit" || e.kind === "agc_available")
    return [t + e.kind.replace("_", " ") + " " + (e.participant || e.area || ""), ""];
  if (e.kind === "mpc_fallback") return [t + "MPC fallback (" + e.status + ")", "refused"];
  if (e.kind === "mpc_vpp_dropped") return [t + "MPC dropped a VPP: " + e.why, "refused"];
  return [t + (e.kind || "event") + (e.delta_mw !== undefined ? ` ${e.delta_mw} MW` : ""), ""];
}

function addServerEvent(e) {
  serverEvents++;
  if (!e || typeof e !== "object") return;
  const [text, kind] = describe(e);
  addEvent(text, kind);
}

// ---- plots -------------------------------------------------------------------------------

function xLabel() { return grid.length ? "simulated time (s)" : "server time (s)"; }

function keysLike(src, re) { return src.keys().filter((k) => re.test(k)); }

function ensureVppCharts(name) {
  if (knownVpps.has(name)) return;
  knownVpps.add(name);
  const p = "vpp_" + name + "_";
  const src = () => (grid.has(p + "p_mw") ? grid : server);
  addChart({title: `VPP ${name}: power, reference, baseline and limits`, unit: "power (MW)",
            source: src, xLabel,
            pick: (s) => [
              {key: p + "p_mw", label: "power (MW)", stroke: "#1f5fbf", width: 1.75},
              {key: p + "p_ref_mw", label: "reference (MW)", stroke: "#d9480f", dash: [6, 3]},
              {key: p + "p_base_mw", label: "baseline (MW)", stroke: "#868e96"},
              {key: p + "p_ch_max_mw", label: "charge limit (MW)", stroke: "#2b8a3e", dash: [2, 3]},
              {key: p + "p_dis_limit_mw", label: "discharge limit (MW)", stroke: "#c2255c",
               dash: [2, 3]}].filter((d) => s.has(d.key)),
            ahead: () => planAhead(name, "p_mw", 1, `MPC plan (MW)`)});
  addChart({title: `VPP ${name}: state of charge in its band [0, 1]`, unit: "SoC (-)",
            source: src, xLabel,
            pick: (s) => [{key: p + "soc", label: "SoC", stroke: "#862e9c", width: 1.75}]
              .filter((d) => s.has(d.key)),
            ahead: () => planAhead(name, "e_mwh", null, "MPC plan (SoC)")});
  addChart({title: `VPP ${name}: devices (at the server)`, unit: "devices", source: () => server,
            xLabel,
            pick: (s) => ["devices_online", "charging", "discharging", "opted_out"]
              .map((k, i) => ({key: p + k, label: k.replace("_", " "), stroke: color(i)}))
              .filter((d) => s.has(d.key))});
  addChart({title: `VPP ${name}: requests and grants (at the server)`, unit: "rate (1/s)",
            source: () => server, xLabel,
            pick: (s) => [{key: p + "request_rate_per_s", label: "requests (1/s)", stroke: color(0)},
                          {key: p + "grant_rate_per_s", label: "grants (1/s)", stroke: color(2)}]
              .filter((d) => s.has(d.key))});
}

// The MPC's plan for `name` ahead of now: its power, or its energy as SoC (scale null).
function planAhead(name, field, scale, label) {
  if (!plan || !plan.vpp || !plan.vpp[name]) return [];
  const values = plan.vpp[name][field] || [];
  const t = values.map((_, k) => plan.plan_t_s + k * plan.sample_s);
  let v = values;
  if (scale === null) {
    const cap = capacities.get(name) || 0;
    if (!(cap > 0)) return [];
    v = values.map((e) => e / cap);
  }
  return [{label, stroke: "#e67700", dash: [4, 3], t, v}];
}

function addChart(spec) { charts.push(new Chart($("charts"), {...spec, onVisible: scheduleRedraw})); }

function gridCharts() {
  addChart({title: "Frequency: centre of inertia and per area", unit: "frequency (Hz)",
            source: () => grid, xLabel,
            pick: (s) => [{key: "f_coi_hz", label: "COI (Hz)", stroke: "#1d2330", width: 1.75},
                          ...keysLike(s, /^f_.+_hz$/).filter((k) => k !== "f_coi_hz")
                            .map((k, i) => ({key: k, label: k.slice(2, -3) + " (Hz)",
                                             stroke: color(i + 1)}))]
              .filter((d) => s.has(d.key))});
  addChart({title: "Area control error and tie flow", unit: "power (MW)", source: () => grid, xLabel,
            pick: (s) => [...keysLike(s, /^ace_.+_mw$/).map((k, i) => ({
                            key: k, label: "ACE " + k.slice(4, -3) + " (MW)", stroke: color(i)})),
                          ...keysLike(s, /^p_tie_.+_mw$/).map((k, i) => ({
                            key: k, label: "tie " + k.slice(6, -3) + " (MW)", stroke: color(i + 4),
                            dash: [5, 3]}))]});
  addChart({title: "Generator outputs", unit: "power (MW)", source: () => grid, xLabel,
            pick: (s) => keysLike(s, /^gen_.+_p_mw$/).map((k, i) => ({
              key: k, label: k.slice(4, -5) + " (MW)", stroke: color(i)}))});
}

function scheduleRedraw() {
  if (redrawPending) return;
  redrawPending = true;
  const wait = Math.max(0, kRedrawMs - (performance.now() - lastRedraw));
  setTimeout(() => requestAnimationFrame(() => {
    redrawPending = false;
    lastRedraw = performance.now();
    for (const c of charts) c.redraw(windowS());
    fillAreas();
  }), wait);
}

function fillAreas() {
  const areas = keysLike(grid, /^ace_.+_mw$/).map((k) => k.slice(4, -3));
  for (const select of document.querySelectorAll(".area-select"))
    if (select.options.length !== areas.length)
      select.replaceChildren(...areas.map((a) => new Option(a, a)));
}

// ---- CSV export of the visible window ----------------------------------------------------

$("export").addEventListener("click", () => {
  const primary = grid.length ? grid : server;
  const t1 = primary.last, t0 = t1 - windowS();
  const csv = columnsToCsv(primary, primary === grid ? [server] : [], t0, t1);
  const a = document.createElement("a");
  a.href = URL.createObjectURL(new Blob([csv], {type: "text/csv"}));
  a.download = `packetgrid-${Math.round(t0)}-${Math.round(t1)}s.csv`;
  a.click();
  setTimeout(() => URL.revokeObjectURL(a.href), 1000);
});

$("window").addEventListener("change", scheduleRedraw);

gridCharts();
checkSession();
