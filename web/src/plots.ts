// Linked plots of one or more runs: uPlot's canvas charts (a run's 11-odd panels drawn in a few
// ms, where Plotly's SVG subplots took 220-340 ms), zooming the time axis of one zooms them all;
// the eigenvalue view below is uPlot's too.
import uPlot from "uplot";
import "uplot/dist/uPlot.min.css";
import type { RunData, StabilityJson, StabilityModel } from "./api";

interface Panel { title: string; unit: string; series: string[]; skipZero?: boolean; angle?: boolean }

// angle: the panel's values are angles (rad) or their rates (rad/s), shown in degrees unless the
// unit toggle says radians; the wheel's rate stays in rad/s, as ω0 is entered
const PANELS: Panel[] = [
  { title: "lean", unit: "rad", series: ["lean"], angle: true },
  { title: "steer", unit: "rad", series: ["steer"], angle: true },
  { title: "wheel rate ω", unit: "rad/s", series: ["wheel_rate"] },  // every model: the driven wheel, positive forward
  { title: "speed", unit: "m/s", series: ["speed"] },
  { title: "lean and steer rates", unit: "rad/s", series: ["lean_rate", "steer_rate"], angle: true },
  { title: "rider lean φ (upper body to frame) and its rate", unit: "rad, rad/s", series: ["rider_lean", "rider_lean_rate"], angle: true },
  { title: "input torques", unit: "N m", series: ["torque"], skipZero: true },
  { title: "controller torques", unit: "N m", series: ["control_torque"], skipZero: true },
  { title: "inertial terms D q̈", unit: "N m", series: ["inertial"] },
  { title: "gravity terms c", unit: "N m", series: ["gravity"] },
  { title: "Coriolis & centrifugal h", unit: "N m", series: ["coriolis"] },
  { title: "energy per part", unit: "J", series: ["kinetic_energy", "potential_energy"] },
  { title: "total energy", unit: "J", series: ["total_energy", "kinetic_energy_total", "potential_energy_total", "spring_energy"] },
  { title: "yaw and pitch", unit: "rad", series: ["yaw", "pitch"], angle: true },
];

/** A curve's name in the legend: the field's words (lean, steer, wheel), never a variable's. */
const WORDS: Record<string, string> = {
  lean_rate: "lean rate", steer_rate: "steer rate", wheel_rate: "wheel rate", rider_lean: "rider lean",
  rider_lean_rate: "rider lean rate", kinetic_energy: "kinetic", potential_energy: "potential",
  total_energy: "total", kinetic_energy_total: "kinetic", potential_energy_total: "potential",
  spring_energy: "hip spring", torque: "torque", control_torque: "torque", inertial: "", gravity: "", coriolis: "",
};
export function curveLabel(name: string, part: string): string {
  const word = WORDS[name] ?? name.replace(/_/g, " ");
  const what = part.replace(/_/g, " ");
  if (!part) return word || name;
  if (name === "torque" || name === "control_torque") return `${what} torque`;
  return word ? `${word} ${what}` : what;
}

/** Tick labels with as many digits as it takes to tell them apart (an energy conserved to
 * 1e-6 J showed "550.904" at two ticks). */
export function distinctTicks(splits: number[]): string[] {
  const fmt = (x: number, p: number) => (x === 0 ? "0" : Math.abs(x) < 1e-3 || Math.abs(x) >= 1e7
    ? x.toExponential(Math.max(0, p - 1)) : String(Number(x.toPrecision(p))));
  for (let p = 3; p <= 15; p++) {
    const out = splits.map((x) => fmt(x, p));
    if (new Set(out).size === out.length) return out;
  }
  return splits.map(String);
}

/** The unit shown for an angle panel: degrees (the page's default) or the library's radians. */
function shownUnit(panel: Panel, degrees: boolean): string {
  return panel.angle && degrees ? panel.unit.replace(/rad/g, "°") : panel.unit;
}

/** The runs' colours: one per run while overlaid (see PlotRun.colour). */
export const RUN_COLOURS: readonly string[] = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#17becf", "#8c564b", "#e377c2"];
const COLOURS = RUN_COLOURS;
const DASH = ["solid", "dash", "dot", "dashdot"];
const DASH_PATTERN: Record<string, number[] | undefined> = { solid: undefined, dash: [7, 4], dot: [2, 3], dashdot: [7, 3, 2, 3] };
const DASH_BORDER: Record<string, string> = { solid: "solid", dash: "dashed", dot: "dotted", dashdot: "double" };  // the legend's marker
const CHART_HEIGHT = 200;

/** A run to plot; `colour`: its own, kept while it is shown (else by its place). */
export interface PlotRun { name: string; data: RunData; colour?: string }

/** One drawn curve, as the page's tests read it back (`#plot-grid`.traces): `name` the
 * variable's (and its part's), `meta` the legend's words, `y` in SI units (radians), drawn
 * times `scale` (180/π for an angle shown in degrees). */
export interface Trace { panel: string; name: string; meta: string; run: number; colour: string; dash: string; y: ArrayLike<number | null>; scale: number }

interface Chart { plot: uPlot; box: HTMLElement }

type Column = ArrayLike<number | null>;

export class Plots {
  private div: HTMLDivElement;
  private key: HTMLDivElement;  // the overlaid runs' colours
  private charts: Chart[] = [];
  private shape = "";  // panels and curves drawn now: the same again updates the data in place
  private syncing = false;
  constructor(root: HTMLElement) {
    this.key = document.createElement("div");
    this.key.id = "run-key";
    this.div = document.createElement("div");
    this.div.id = "plot-grid";
    root.append(this.key, this.div);
    // the charts are sized in pixels: follow the panel's width (window, phone rotation)
    new ResizeObserver(() => this.resize()).observe(this.div);
  }

  /** Linked panels (every time axis follows the others: zoom one, zoom all; double-click to
   * reset; the cursor's time and values shown in every panel's legend, below its chart).
   *
   * One style rule everywhere: a single run's curves differ by colour; overlaid runs differ by
   * colour (one per run, named in the key above the plots) and a run's curves in a panel by
   * dash. Panels of torques that are all zero are left out. Drawing the same panels and curves
   * again (a new run of the same model) only replaces the data. */
  /** Angles in degrees (the default) or radians: the unit toggle above the plots. */
  degrees = localStorage.getItem("robi.angles") !== "rad";
  private last: PlotRun[] = [];

  /** Show angles in degrees or radians, and draw the runs shown again. */
  setDegrees(degrees: boolean): Promise<void> {
    this.degrees = degrees;
    localStorage.setItem("robi.angles", degrees ? "deg" : "rad");
    return this.show(this.last);
  }

  async show(runs: PlotRun[]): Promise<void> {
    this.last = runs;
    const present = (p: Panel) => runs.some((r) => p.series.some((s) => s in r.data.variables));
    const nonzero = (p: Panel) => !p.skipZero || runs.some((r) => p.series.some((s) =>
      r.data.variables[s]?.columns.some((c) => Array.prototype.some.call(c, (x: number | null) => x !== 0 && x !== null))));  // NaN is null by now
    const panels = PANELS.filter((p) => present(p) && nonzero(p));
    const overlay = runs.length > 1;
    const traces: Trace[] = [];
    const built = panels.map((panel) => {
      const curves: Trace[] = [];
      const tables: uPlot.AlignedData[] = [];
      runs.forEach((run, r) => {
        const v = run.data.variables;
        const columns: Column[] = [];  // this run's curves in this panel
        for (const name of panel.series) {
          const variable = v[name];
          if (!variable) continue;
          const labels = variable.dims.length === 2 ? run.data.labels[variable.dims[1]] ?? [] : [""];
          const scale = panel.angle && this.degrees ? 180 / Math.PI : 1;
          variable.columns.forEach((y, j) => {
            const label = labels[j] ? `${name.replace("_energy", "")} ${labels[j]}` : name;
            const words = curveLabel(name, labels[j] ?? "");
            const curve = columns.length;
            curves.push({
              panel: panel.title, name: label, meta: overlay ? `#${r + 1} ${words}` : words, run: r, y, scale,
              colour: overlay ? run.colour ?? COLOURS[r % COLOURS.length] : COLOURS[curve % COLOURS.length],
              dash: overlay ? DASH[curve % DASH.length] : "solid",
            });
            columns.push(scale === 1 ? y : Array.from(y, (v) => (v === null ? null : v * scale)));
          });
        }
        tables.push([run.data.time, ...columns] as uPlot.AlignedData);
      });
      traces.push(...curves);
      // runs sampled at other times: one time axis, each curve joined across the others' times
      const data = tables.length === 1 ? tables[0] : uPlot.join(tables);
      return { panel, curves, data };
    });
    const shape = JSON.stringify([this.degrees, built.map((b) => [b.panel.title, b.curves.map((c) => [c.meta, c.colour, c.dash])])]);
    if (shape === this.shape) {
      built.forEach((b, k) => this.charts[k].plot.setData(b.data));
    } else {
      for (const c of this.charts) c.plot.destroy();
      this.div.replaceChildren();
      this.charts = built.map((b) => this.chart(b.panel, b.curves, b.data));
      this.shape = shape;
    }
    this.div.dataset.panels = panels.map((p) => `${p.title} / ${shownUnit(p, this.degrees)}`).join("|");
    const head = document.querySelector<HTMLElement>(".plots-head");
    if (head) head.hidden = panels.length === 0;  // the unit toggle, once there are plots
    (this.div as unknown as { traces: Trace[] }).traces = traces;
    (this.div as unknown as { plots: uPlot[] }).plots = this.charts.map((c) => c.plot);  // for tests
    this.key.replaceChildren(...(overlay ? runs.map((run, r) => {
      const item = document.createElement("span");
      item.className = "run-key";
      item.style.color = run.colour ?? COLOURS[r % COLOURS.length];
      item.textContent = `— #${r + 1} ${run.name}`;
      return item;
    }) : []));
  }

  private chart(panel: Panel, curves: Trace[], data: uPlot.AlignedData): Chart {
    const box = document.createElement("div");
    box.className = "plot-panel";
    const title = document.createElement("div");
    title.className = "plot-title";
    const bold = document.createElement("b");
    bold.textContent = panel.title;
    title.append(bold, ` / ${shownUnit(panel, this.degrees)}`);
    box.append(title);
    this.div.append(box);
    // six significant digits; small values in powers of ten (not 0.00000902084)
    const number = (v: number | null) => (v == null || !Number.isFinite(v) ? "–"
      : v !== 0 && Math.abs(v) < 1e-3 ? v.toExponential(5) : Number(v.toPrecision(6)).toString());
    const opts: uPlot.Options = {
      width: Math.max(box.clientWidth, 200), height: CHART_HEIGHT,
      scales: { x: { time: false } },
      // one time under the cursor in every panel (no horizontal line: each panel's own values)
      cursor: { sync: { key: "robi-time" }, drag: { x: true, y: false }, y: false },
      legend: { live: true, markers: { dash: (_u, i) => DASH_BORDER[curves[i - 1]?.dash ?? "solid"] } },
      axes: [
        { label: "time t / s", labelSize: 16, size: 34, font: "11px sans-serif", labelFont: "11px sans-serif" },
        { label: shownUnit(panel, this.degrees), labelSize: 16, font: "11px sans-serif", labelFont: "11px sans-serif",
          // wide enough for the longest tick label (an energy of 1234.5678 J)
          size: (_u, values) => 22 + 6.5 * Math.max(3, ...(values ?? []).map((s) => String(s).length)),
          values: (_u, splits) => distinctTicks(splits) },
      ],
      series: [
        { label: "t / s", value: (_u, v) => number(v) },
        ...curves.map((c) => ({ label: c.meta, stroke: c.colour, dash: DASH_PATTERN[c.dash], width: 1.5, spanGaps: true, value: (_u: uPlot, v: number | null) => number(v) })),
      ],
      hooks: { setScale: [(u: uPlot, key: string) => { if (key === "x") this.follow(u); }] },
    };
    const plot = new uPlot(opts, data, box);
    return { plot, box };
  }

  /** Every chart's time axis as the one just zoomed (or reset). */
  private follow(source: uPlot): void {
    if (this.syncing) return;
    this.syncing = true;
    const { min, max } = source.scales.x;
    for (const c of this.charts) {
      if (c.plot !== source && min != null && max != null && (c.plot.scales.x.min !== min || c.plot.scales.x.max !== max))
        c.plot.setScale("x", { min, max });
    }
    this.syncing = false;
  }

  private resize(): void {
    for (const c of this.charts) {
      const width = Math.max(c.box.clientWidth, 200);
      if (Math.abs(width - c.plot.width) > 1) c.plot.setSize({ width, height: CHART_HEIGHT });
    }
  }
}

export type StabilityData = StabilityJson;

/** A model's modes named at the top speed by the server (``mode_names``): one label per name,
 * on the eigenvalue's real part (the upper half of a complex pair). */
function namedModes(m: StabilityModel, top: number): { name: string; re: number; im: number }[] {
  const re = m.real[top] ?? [], im = m.imag[top] ?? [];
  const out: { name: string; re: number; im: number }[] = [];
  (m.modes ?? []).forEach((name, i) => {
    const r = re[i], j = im[i] ?? 0;
    if (name !== "mode" && r != null && Number.isFinite(r) && !out.some((o) => o.name === name) && (j ?? 0) >= 0)
      out.push({ name, re: r, im: Math.abs(j ?? 0) });
  });
  return out;
}

/** The models' colours, in the order the server lists them (the registry's). */
const MODEL_COLOURS = ["#d62728", "#1f77b4", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2"];

/** Eigenvalues against speed, as the BicycleParameters app shows them and more: real parts
 * above, imaginary parts below (linked speed axes: zoom either, double-click to reset), the
 * Whipple modes named, weave and capsize speeds marked and the self-stable range shaded; ROBI
 * beside it, and a closed loop if asked. uPlot's canvas charts: ~8,000 points drawn in a few ms,
 * where Plotly's SVG markers took 0.9 s (and its bundle 0.6 s to parse) here. */
export function plotStability(div: HTMLElement, s: StabilityData): void {
  stabilityView?.destroy();
  stabilityView = new StabilityView(div, s);
}

let stabilityView: StabilityView | null = null;

const STABILITY_GREEN = "#2ca02c";
const RE_LABEL = "Re λ / (1/s)", IM_LABEL = "|Im λ| / (rad/s)";

class StabilityView {
  private charts: uPlot[] = [];
  private readonly box = document.createElement("div");
  private readonly observer: ResizeObserver;
  private syncing = false;

  constructor(div: HTMLElement, s: StabilityData) {
    const groups: { name: string; colour: string; re: (number | null)[][]; im?: (number | null)[][] }[] = [];
    if (s.closed_loop_real) groups.push({ name: `closed loop (${s.closed_loop_model}): ${s.closed_loop_name}`, colour: STABILITY_GREEN, re: s.closed_loop_real });
    const colourOf = new Map(s.models.map((m, k) => [m.kind, MODEL_COLOURS[k % MODEL_COLOURS.length]]));
    // the dearest to read first in the legend: a model that is self-stable somewhere
    const listed = [...s.models].sort((a, b) => Number(b.stable.length > 0) - Number(a.stable.length > 0));
    for (const m of listed) groups.push({ name: m.title, colour: colourOf.get(m.kind)!, re: m.real, im: m.imag });
    // one series per mode column (the eigenvalues at each speed, in the server's order)
    const columns = (rows: (number | null)[][], abs: boolean) => {
      const width = rows.reduce((n, r) => Math.max(n, r.length), 0);
      return Array.from({ length: width }, (_, m) => rows.map((r) => {
        const v = r[m];
        return v == null || !Number.isFinite(v) ? null : abs ? Math.abs(v) : v;
      }));
    };
    const reCols = groups.map((g) => columns(g.re, false));
    const imCols = groups.map((g) => (g.im ? columns(g.im, true) : []));
    // a range that shows the modes, not the castering root's −∞: a robust spread around zero
    const reals = s.models.flatMap((m) => m.real.flat()).filter((v): v is number => v != null && Number.isFinite(v)).sort((a, b) => a - b);
    const q = (f: number) => (reals.length ? reals[Math.floor(f * (reals.length - 1))] : 0);
    const hi = Math.max(q(0.98), 1), lo = Math.max(q(0.01), -3 * Math.max(hi, 4));
    // each self-stable range shaded; its ends marked by the mode that crosses there
    const marks: { v: number; label: string }[] = [];
    const bands: { from: number; to: number }[] = [];
    for (const m of s.models) {
      for (const r of m.stable) {
        bands.push(r);
        if (r.from_mode) marks.push({ v: r.from, label: `${r.from_mode} ${r.from.toFixed(2)} m/s` });
        if (r.to_mode) marks.push({ v: r.to, label: `${r.to_mode} ${r.to.toFixed(2)} m/s` });
      }
    }
    const top = s.speed.length - 1;
    const modes = s.models.flatMap((m) => namedModes(m, top).map((n) => ({ ...n, colour: colourOf.get(m.kind)! })));
    const legend = document.createElement("div");
    legend.className = "stability-legend";
    this.box.className = "stability-charts";
    div.replaceChildren(this.box, legend);

    const decorate = (labels: boolean) => ({
      // under the points: the self-stable band; over them: the marked speeds and mode names
      drawClear: [(u: uPlot) => {
        const { ctx } = u, { top: y0, height } = u.bbox;
        ctx.save();
        ctx.fillStyle = "rgba(44, 160, 44, 0.1)";
        for (const band of bands) {
          const x0 = u.valToPos(band.from, "x", true), x1 = u.valToPos(band.to, "x", true);
          ctx.fillRect(x0, y0, x1 - x0, height);
        }
        ctx.restore();
      }],
      draw: [(u: uPlot) => {
        const { ctx } = u, { left, top: y0, width, height } = u.bbox, px = devicePixelRatio;
        ctx.save();
        ctx.beginPath();
        ctx.rect(left, y0, width, height);
        ctx.clip();
        if (labels) {  // the zero line
          const z = u.valToPos(0, "y", true);
          ctx.strokeStyle = "#444";
          ctx.lineWidth = px;
          ctx.beginPath(); ctx.moveTo(left, z); ctx.lineTo(left + width, z); ctx.stroke();
        }
        ctx.font = `${10 * px}px sans-serif`;
        for (const m of marks) {
          const x = u.valToPos(m.v, "x", true);
          ctx.strokeStyle = STABILITY_GREEN;
          ctx.lineWidth = px;
          ctx.setLineDash([5 * px, 4 * px]);
          ctx.beginPath(); ctx.moveTo(x, y0); ctx.lineTo(x, y0 + height); ctx.stroke();
          ctx.setLineDash([]);
        }
        ctx.restore();
        if (!labels) return;
        // the named modes at the top speed, in the margin right of the points (over none of
        // them), one below the other, a leader from each to its eigenvalue; a mode beyond the
        // chart's range says so, with its value, its leader to the edge it is beyond
        ctx.save();
        ctx.font = `${10 * px}px sans-serif`;
        ctx.textBaseline = "middle";
        ctx.textAlign = "left";
        const xr = left + width, gap = 12 * px;
        const placed = modes.map((m) => {
          const off = m.re < lo ? "below" : m.re > hi ? "above" : "";
          const y = u.valToPos(Math.min(Math.max(m.re, lo), hi), "y", true);
          const text = off ? `${m.name} ${off === "below" ? "↓" : "↑"} ${m.re.toFixed(1)}` : m.name;
          return { ...m, y, ly: y, off, text };
        }).sort((a, b) => a.y - b.y);
        for (let k = 1; k < placed.length; k++) placed[k].ly = Math.max(placed[k].ly, placed[k - 1].ly + gap);
        const over = placed.length ? placed[placed.length - 1].ly - (y0 + height) : 0;
        if (over > 0) for (const p of placed) p.ly -= over;  // kept inside the panel's height
        for (const p of placed) {
          ctx.fillStyle = ctx.strokeStyle = p.colour;
          ctx.lineWidth = px;
          if (p.off) ctx.setLineDash([2 * px, 2 * px]);
          ctx.beginPath(); ctx.moveTo(xr, p.y); ctx.lineTo(xr + 8 * px, p.ly); ctx.stroke();
          ctx.setLineDash([]);
          ctx.fillText(p.text, xr + 10 * px, p.ly);
        }
        u.root.dataset.modeLabels = JSON.stringify(placed.map((p) => ({ name: p.name, text: p.text, x: (xr + 10 * px) / px, y: p.ly / px, right: xr / px, off: p.off })));
        ctx.restore();
        // the marked speeds named above the panel (off the points), on two lines, so that
        // they do not overlap on a narrow screen
        ctx.save();
        ctx.font = `${10 * px}px sans-serif`;
        ctx.fillStyle = STABILITY_GREEN;
        ctx.textBaseline = "bottom";
        marks.forEach((m, row) => {
          const x = u.valToPos(m.v, "x", true), w = ctx.measureText(m.label).width;
          ctx.fillText(m.label, Math.min(Math.max(x - w / 2, 0), u.ctx.canvas.width - w), y0 - (3 + 13 * (marks.length - 1 - row)) * px);
        });
        ctx.restore();
      }],
      setScale: [(u: uPlot, key: string) => { if (key === "x") this.follow(u); }],
    });
    const points = (colour: string) => ({ stroke: colour, fill: colour, width: 0, paths: () => null, points: { show: true, size: 4, width: 0, fill: colour, stroke: colour } });
    const width = Math.max(this.box.clientWidth || div.clientWidth, 260);
    const make = (cols: (number | null)[][][], label: string, height: number, bottom: boolean, range: uPlot.Scale["range"]) => {
      const series: uPlot.Series[] = [{ label: "v / (m/s)" }];
      cols.forEach((g, k) => g.forEach(() => series.push({ label: groups[k].name, ...points(groups[k].colour) } as uPlot.Series)));
      const data = [s.speed, ...cols.flat()] as uPlot.AlignedData;
      const opts: uPlot.Options = {
        // the right margin holds the modes' names (both panels, so their speeds line up)
        width, height, legend: { show: false }, padding: [bottom ? 8 : 34, 92, 0, 0],
        scales: { x: { time: false }, y: { range } },
        cursor: { sync: { key: "robi-speed" }, drag: { x: true, y: false }, points: { show: false } },
        axes: [
          bottom ? { label: "forward speed v / (m/s)" } : { values: (_u, splits) => splits.map(() => ""), size: 12 },
          { label, size: 52 },
        ],
        series, hooks: decorate(!bottom),
      };
      const el = document.createElement("div");
      this.box.appendChild(el);
      const chart = new uPlot(opts, data, el);
      chart.root.dataset.panel = label;
      return chart;
    };
    const pad = 0.05 * (hi - lo);
    this.charts = [
      make(reCols, RE_LABEL, 250, false, [lo - pad, hi + pad]),
      make(imCols, IM_LABEL, 200, true, (_u, _min, max) => [0, Number.isFinite(max) && max > 0 ? 1.05 * max : 1]),
    ];
    // the legend: one entry per model, toggling its points in both panels
    const readout = document.createElement("span");
    readout.className = "stability-readout";
    for (const [k, g] of groups.entries()) {
      const entry = document.createElement("button");
      entry.type = "button";
      entry.className = "stability-key";
      entry.innerHTML = `<i style="background:${g.colour}"></i>`;
      entry.append(g.name);
      entry.addEventListener("click", () => {
        const off = entry.classList.toggle("off");
        this.charts.forEach((chart, panel) => {
          const before = (panel === 0 ? reCols : imCols).slice(0, k).reduce((n, c) => n + c.length, 0);
          const count = (panel === 0 ? reCols : imCols)[k].length;
          for (let i = 0; i < count; i++) chart.setSeries(1 + before + i, { show: !off });
        });
      });
      legend.appendChild(entry);
    }
    legend.appendChild(readout);
    this.charts[0].hooks.setCursor = [(u: uPlot) => {
      const i = u.cursor.idx;
      readout.textContent = i == null ? "" : `v = ${s.speed[i].toFixed(2)} m/s`;
    }];
    // what the view shows, for tests and tools (the canvas has no text to read)
    (div as unknown as { view: object }).view = {
      panels: [RE_LABEL, IM_LABEL], linkedSpeed: true, marks: marks.map((m) => m.label),
      modes: modes.map((m) => m.name), legend: groups.map((g) => g.name),
      points: [reCols, imCols].flat(3).filter((v) => v !== null).length,
      speedRanges: () => this.charts.map((c) => [c.scales.x.min, c.scales.x.max]),
      shown: () => this.charts.map((c) => c.series.slice(1).filter((x) => x.show).length),
    };
    div.dataset.modes = modes.map((m) => m.name).join(",");
    this.observer = new ResizeObserver(() => this.resize());
    this.observer.observe(this.box);
  }

  /** Both panels' speed axes as the one just zoomed (or reset). */
  private follow(source: uPlot): void {
    if (this.syncing) return;
    this.syncing = true;
    const { min, max } = source.scales.x;
    for (const c of this.charts) {
      if (c !== source && min != null && max != null && (c.scales.x.min !== min || c.scales.x.max !== max)) c.setScale("x", { min, max });
    }
    this.syncing = false;
  }

  private resize(): void {
    const width = Math.max(this.box.clientWidth, 260);
    for (const c of this.charts) if (Math.abs(width - c.width) > 1) c.setSize({ width, height: c.height });
  }

  destroy(): void {
    this.observer.disconnect();
    for (const c of this.charts) c.destroy();
  }
}
