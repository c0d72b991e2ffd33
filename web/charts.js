// The dashboard's plots (docs/dashboard.md), drawn with uPlot: each reads its series from a
// ring buffer (timeseries.js) and may draw series ahead of now (the MPC's plan). A plot is
// built again only when the series it has to draw change (an area, a machine or a plan
// appears); otherwise a redraw sets its data.
"use strict";

const kPalette = ["#1f5fbf", "#d9480f", "#2b8a3e", "#862e9c", "#e67700", "#0b7285", "#c2255c",
                  "#5f3dc4", "#495057", "#a61e4d"];

function color(i) { return kPalette[i % kPalette.length]; }

function nulls(n) { return new Array(n).fill(null); }

// Tick labels with as many decimals as their spacing needs (59.995 and 60.005 Hz apart).
function tickValues(u, splits) {
  const step = splits.length > 1 ? Math.abs(splits[1] - splits[0]) : 1;
  const digits = step > 0 ? Math.min(6, Math.max(0, -Math.floor(Math.log10(step)))) : 0;
  return splits.map((v) => (v === null ? "" : v.toFixed(digits)));
}

// Samples k0.. of `src` for `keys`, at most `pairs` buckets: each bucket becomes two points,
// its minimum and its maximum per series (a frequency nadir survives), so that a plot never
// draws more than two points per pixel column however long the window.
function decimated(src, keys, k0, pairs) {
  const t = src.t, n = t.length - k0;
  const cols = keys.map((k) => src.column(k));
  if (n <= 2 * pairs) return [t.slice(k0), ...cols.map((c) => c.slice(k0))];
  const bucket = Math.ceil(n / pairs);
  const x = [], ys = cols.map(() => []);
  for (let b = k0; b < t.length; b += bucket) {
    const e = Math.min(b + bucket, t.length);
    x.push(t[b], t[e - 1]);
    cols.forEach((c, j) => {
      let lo = null, hi = null;
      for (let i = b; i < e; i++) {
        const v = c[i];
        if (v === null) continue;
        if (lo === null || v < lo) lo = v;
        if (hi === null || v > hi) hi = v;
      }
      ys[j].push(lo, hi);
    });
  }
  return [x, ...ys];
}

class Chart {
  // spec: {title, unit, pick(src) -> [{key, label, stroke, dash, width}],
  //        ahead() -> [{label, stroke, dash, t: [], v: []}], source() -> Columns, xLabel()}
  constructor(parent, spec) {
    this.spec = spec;
    this.box = document.createElement("div");
    this.box.className = "chart";
    const h = document.createElement("h3");
    h.textContent = spec.title;
    this.plotBox = document.createElement("div");
    this.box.append(h, this.plotBox);
    this.box.hidden = true;  // until it has something to draw
    parent.append(this.box);
    this.plot = null;
    this.signature = "";
    // Plots scrolled out of view are not drawn (a redraw costs the machine that may also run
    // the simulation); one that comes into view is drawn at the next redraw.
    this.visible = true;
    new IntersectionObserver((entries) => {
      this.visible = entries.some((e) => e.isIntersecting);
      if (this.visible && spec.onVisible) spec.onVisible();
    }).observe(this.box);
  }

  build(series, ahead, xLabel) {
    if (this.plot) this.plot.destroy();
    const width = Math.max(300, this.plotBox.clientWidth || 420);
    const s = [{label: xLabel}];
    for (const d of series)
      s.push({label: d.label, stroke: d.stroke, width: d.width || 1.25, dash: d.dash,
              points: {show: false}});
    for (const a of ahead)
      s.push({label: a.label, stroke: a.stroke, width: 1.25, dash: a.dash || [3, 3],
              points: {show: false}, paths: uPlot.paths.stepped({align: 1}), spanGaps: true});
    const self = this;
    this.plot = new uPlot({
      width, height: 135,
      legend: {live: false},
      cursor: {drag: {x: false, y: false}},
      scales: {x: {time: false, range: (u, min, max) => self.xRange || [min, max]}},
      axes: [{label: xLabel, size: 34, labelSize: 14},
             {label: this.spec.unit, size: 58, labelSize: 14, values: tickValues}],
      series: s,
    }, [[]].concat(s.slice(1).map(() => [])), this.plotBox);
  }

  redraw(windowS) {
    const src = this.spec.source();
    if (!src || src.length === 0) return;
    const series = this.spec.pick(src);
    if (series.length === 0) return;
    if (!this.box.hidden && !this.visible) {
      this.box.dataset.points = String(src.received);
      return;
    }
    this.box.hidden = false;
    const last = src.last;
    // The plan, as steps from now, is drawn ahead at most half as far as the past on show
    // (a minute at least), so that the past stays readable.
    const span = Math.min(windowS, last - src.t[0]);
    const horizon = last + Math.max(60, span / 2);
    const ahead = (this.spec.ahead ? this.spec.ahead() : []).map((a) => {
      const pts = [];
      for (let i = 0; i < a.t.length; i++) {
        const next = i + 1 < a.t.length ? a.t[i + 1] : Infinity;
        if (next <= last || a.t[i] > horizon) continue;
        pts.push([Math.max(a.t[i], last + 1e-6), a.v[i]]);
      }
      return {...a, t: pts.map((p) => p[0]), v: pts.map((p) => p[1])};
    }).filter((a) => a.t.length > 0);
    const xLabel = this.spec.xLabel();
    const signature = [xLabel, ...series.map((d) => d.key), ...ahead.map((a) => a.label)].join("|");
    if (signature !== this.signature) {
      this.build(series, ahead, xLabel);
      this.signature = signature;
    }
    const k = src.lowerBound(last - windowS);
    const [xs, ...ys] = decimated(src, series.map((d) => d.key), k,
                                  Math.max(100, this.plotBox.clientWidth || 400));
    // The plan's instants ahead of now, merged into one ascending axis.
    const aheadT = [...new Set(ahead.flatMap((a) => a.t))].sort((p, q) => p - q);
    const x = xs.concat(aheadT);
    const data = [x];
    for (const y of ys) data.push(y.concat(nulls(aheadT.length)));
    for (const a of ahead) {
      const byT = new Map(a.t.map((t, i) => [t, a.v[i]]));
      data.push(nulls(xs.length).concat(aheadT.map((t) => (byT.has(t) ? byT.get(t) : null))));
    }
    this.xRange = [xs[0], aheadT.length ? aheadT[aheadT.length - 1] : Math.max(last, xs[0] + 1)];
    this.plot.setData(data);
    this.box.dataset.points = String(src.received);  // samples in all (the tests read it)
  }
}
