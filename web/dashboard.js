// The operator's dashboard (docs/dashboard.md): signs in with a viewer or operator token and
// follows the server's /api/state, a VPP's power, reference and baseline plotted over the
// last 15 minutes. Everything comes from this server (its Content-Security-Policy says so);
// server text is set as text, never as markup.
"use strict";

const kWindowS = 15 * 60;   // the ring buffer: the last 15 minutes of server time
const kPollMs = 200;

let token = "";
let timer = 0;
const vpps = new Map();     // name -> {t, p, ref, base, plot, table}

function setStatus(text, kind) {
  const s = document.getElementById("status");
  s.textContent = text;
  s.className = "status " + (kind || "");
}

function row(table, label, value) {
  const tr = table.insertRow();
  tr.insertCell().textContent = label;
  tr.insertCell().textContent = value;
}

function fixed(x, digits) {
  return typeof x === "number" ? x.toFixed(digits) : "-";
}

function makeVpp(name) {
  const section = document.createElement("div");
  section.className = "vpp";
  const title = document.createElement("h2");
  title.textContent = "VPP " + name;
  document.getElementById("vpps").append(title, section);
  const chart = document.createElement("div");
  const table = document.createElement("table");
  section.append(chart, table);
  const v = {t: [], p: [], ref: [], base: [], table};
  v.plot = new uPlot({
    width: 900, height: 280,
    scales: {x: {time: false}},
    axes: [{label: "server time (s)"}, {label: "power (MW)"}],
    series: [{label: "t (s)"},
             {label: "power (MW)", stroke: "#1f5fbf", width: 1.5},
             {label: "reference (MW)", stroke: "#d9480f", dash: [6, 4]},
             {label: "baseline (MW)", stroke: "#868e96"}],
  }, [[], [], [], []], chart);
  vpps.set(name, v);
  return v;
}

function showVpp(name, s, t) {
  const v = vpps.get(name) || makeVpp(name);
  v.t.push(t); v.p.push(s.p_mw); v.ref.push(s.p_ref_mw); v.base.push(s.p_base_mw);
  while (v.t.length > 0 && v.t[0] < t - kWindowS) {
    v.t.shift(); v.p.shift(); v.ref.shift(); v.base.shift();
  }
  v.plot.setData([v.t, v.p, v.ref, v.base]);
  v.table.replaceChildren();
  row(v.table, "power (MW)", fixed(s.p_mw, 3));
  row(v.table, "reference (MW)", fixed(s.p_ref_mw, 3));
  row(v.table, "state of charge", fixed(s.soc, 3));
  row(v.table, "devices online", String(s.devices_online));
  row(v.table, "charging", String(s.charging));
  row(v.table, "opted out", String(s.opted_out));
}

function showServer(server) {
  const table = document.getElementById("server");
  table.replaceChildren();
  for (const key of ["connections_open", "frames", "items", "http_errors", "rate_limited_frames",
                     "oversize_closes", "timeouts"])
    if (key in server) row(table, key.replaceAll("_", " "), String(server[key]));
}

async function poll() {
  try {
    const r = await fetch("/api/state", {headers: {Authorization: "Bearer " + token},
                                         cache: "no-store"});
    if (r.status === 401 || r.status === 403) {
      signOut("the server refused the token");
      return;
    }
    if (!r.ok) throw new Error("HTTP " + r.status);
    const state = await r.json();
    for (const [name, s] of Object.entries(state.vpp || {})) showVpp(name, s, state.t_s);
    showServer(state.server || {});
    setStatus("live", "live");
  } catch (e) {
    setStatus("no answer from the server (" + e.message + ")", "error");
  }
  timer = setTimeout(poll, kPollMs);
}

function signOut(why) {
  clearTimeout(timer);
  token = "";
  document.getElementById("views").hidden = true;
  document.getElementById("signin").hidden = false;
  setStatus(why, "error");
}

document.getElementById("signin").addEventListener("submit", (e) => {
  e.preventDefault();
  const field = document.getElementById("token");
  token = field.value.trim();
  field.value = "";
  if (!token) return;
  document.getElementById("signin").hidden = true;
  document.getElementById("views").hidden = false;
  setStatus("connecting");
  poll();
});
