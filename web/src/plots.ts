// Linked plots of one or more runs: uPlot's canvas charts (a run's 11-odd panels drawn in a few
// ms, where Plotly's SVG subplots took 220-340 ms), zooming the time axis of one zooms them all;
// the eigenvalue view below stays on Plotly.
import uPlot from "uplot";
import "uplot/dist/uPlot.min.css";
import type PlotlyType from "plotly.js-basic-dist-min";
import type { RunData } from "./api";

// Plotly's basic bundle (scatter, bar, pie), loaded apart (its own chunk) for the eigenvalue
// view, so the page is ready before it is parsed.
let plotly: Promise<typeof PlotlyType> | null = null;
export function loadPlotly(): Promise<typeof PlotlyType> {
  plotly ??= import("plotly.js-basic-dist-min").then((m) => m.default);
  return plotly;
}

interface Panel { title: string; unit: string; series: string[]; skipZero?: boolean }

const PANELS: Panel[] = [
  { title: "lean", unit: "rad", series: ["lean"] },
  { title: "steer", unit: "rad", series: ["steer"] },
  { title: "wheel rate ω", unit: "rad/s", series: ["wheel_rate"] },  // every model: the driven wheel, positive forward
  { title: "speed", unit: "m/s", series: ["speed"] },
  { title: "lean and steer rates", unit: "rad/s", series: ["lean_rate", "steer_rate"] },
  { title: "rider lean φ (upper body to frame) and its rate", unit: "rad, rad/s", series: ["rider_lean", "rider_lean_rate"] },
  { title: "input torques", unit: "N m", series: ["torque"], skipZero: true },
  { title: "controller torques", unit: "N m", series: ["control_torque"], skipZero: true },
  { title: "inertial terms D q̈", unit: "N m", series: ["inertial"] },
  { title: "gravity terms c", unit: "N m", series: ["gravity"] },
  { title: "Coriolis & centrifugal h", unit: "N m", series: ["coriolis"] },
  { title: "energy per part", unit: "J", series: ["kinetic_energy", "potential_energy"] },
  { title: "total energy", unit: "J", series: ["total_energy", "kinetic_energy_total", "potential_energy_total", "spring_energy"] },
  { title: "yaw and pitch", unit: "rad", series: ["yaw", "pitch"] },
];
const COLOURS = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#17becf", "#8c564b", "#e377c2"];
const DASH = ["solid", "dash", "dot", "dashdot"];
const DASH_PATTERN: Record<string, number[] | undefined> = { solid: undefined, dash: [7, 4], dot: [2, 3], dashdot: [7, 3, 2, 3] };
const DASH_BORDER: Record<string, string> = { solid: "solid", dash: "dashed", dot: "dotted", dashdot: "double" };  // the legend's marker
const CHART_HEIGHT = 200;

export interface PlotRun { name: string; data: RunData }

/** One drawn curve, as the page's tests read it back (`#plot-grid`.traces). */
export interface Trace { panel: string; name: string; meta: string; run: number; colour: string; dash: string; y: ArrayLike<number | null> }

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
  async show(runs: PlotRun[]): Promise<void> {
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
          variable.columns.forEach((y, j) => {
            const label = labels[j] ? `${name.replace("_energy", "")} ${labels[j]}` : name;
            const curve = columns.length;
            curves.push({
              panel: panel.title, name: label, meta: overlay ? `#${r + 1} ${label}` : label, run: r, y,
              colour: overlay ? COLOURS[r % COLOURS.length] : COLOURS[curve % COLOURS.length],
              dash: overlay ? DASH[curve % DASH.length] : "solid",
            });
            columns.push(y);
          });
        }
        tables.push([run.data.time, ...columns] as uPlot.AlignedData);
      });
      traces.push(...curves);
      // runs sampled at other times: one time axis, each curve joined across the others' times
      const data = tables.length === 1 ? tables[0] : uPlot.join(tables);
      return { panel, curves, data };
    });
    const shape = JSON.stringify(built.map((b) => [b.panel.title, b.curves.map((c) => [c.meta, c.colour, c.dash])]));
    if (shape === this.shape) {
      built.forEach((b, k) => this.charts[k].plot.setData(b.data));
    } else {
      for (const c of this.charts) c.plot.destroy();
      this.div.replaceChildren();
      this.charts = built.map((b) => this.chart(b.panel, b.curves, b.data));
      this.shape = shape;
    }
    this.div.dataset.panels = panels.map((p) => `${p.title} / ${p.unit}`).join("|");
    (this.div as unknown as { traces: Trace[] }).traces = traces;
    this.key.replaceChildren(...(overlay ? runs.map((run, r) => {
      const item = document.createElement("span");
      item.className = "run-key";
      item.style.color = COLOURS[r % COLOURS.length];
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
    title.append(bold, ` / ${panel.unit}`);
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
        { label: panel.unit, labelSize: 16, font: "11px sans-serif", labelFont: "11px sans-serif",
          // wide enough for the longest tick label (an energy of 1234.5678 J)
          size: (_u, values) => 22 + 6.5 * Math.max(3, ...(values ?? []).map((s) => String(s).length)) },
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

export interface StabilityData { speed: number[]; robi_real: number[][]; whipple_real: number[][]; whipple_imag: number[][]; robi_imag: number[][]; weave_speed: number | null; capsize_speed: number | null; whipple_modes?: string[]; closed_loop_real?: (number | null)[][]; closed_loop_name?: string; closed_loop_model?: string }

/** Name the Whipple bicycle's modes at the top speed: the complex pair weave, the most negative
 * real root castering, the other real root capsize (Meijaard et al. 2007, fig. 3). */
function whippleModes(s: StabilityData): { name: string; re: number; im: number }[] {
  const k = s.speed.length - 1;
  const re = s.whipple_real[k], im = s.whipple_imag[k];
  if (s.whipple_modes) {  // the server's names (a leaning rider's own mode by its eigenvector)
    const out: { name: string; re: number; im: number }[] = [];
    s.whipple_modes.forEach((name, i) => {
      if (name !== "mode" && Number.isFinite(re[i]) && !out.some((m) => m.name === name) && (im[i] ?? 0) >= 0)
        out.push({ name, re: re[i], im: Math.abs(im[i] ?? 0) });
    });
    return out;
  }
  const roots = re.map((r, i) => ({ re: r, im: Math.abs(im[i] ?? 0) })).filter((r) => Number.isFinite(r.re));
  const real = roots.filter((r) => r.im < 1e-9).sort((a, b) => a.re - b.re);
  const pair = roots.filter((r) => r.im >= 1e-9);
  const out: { name: string; re: number; im: number }[] = [];
  if (pair.length) out.push({ name: "weave", ...pair[0] });
  if (real.length >= 1) out.push({ name: "castering", ...real[0] });
  if (real.length >= 2) out.push({ name: "capsize", ...real[real.length - 1] });
  return out;
}

/** Eigenvalues against speed, as the BicycleParameters app shows them and more: real parts
 * above, imaginary parts below (linked speed axes), the Whipple modes named, weave and capsize
 * speeds marked and the self-stable range shaded; ROBI beside it, and a closed loop if asked. */
export async function plotStability(div: HTMLElement, s: StabilityData): Promise<void> {
  const traces: object[] = [];
  const dot = (color: string, size = 3) => ({ mode: "markers", marker: { size, color } });
  const series = (name: string, rows: (number | null)[][], color: string, axis: "y" | "y2", group: string, abs = false) => {
    const width = rows.reduce((n, r) => Math.max(n, r.length), 0);
    for (let m = 0; m < width; m++) {
      // one legend entry per model: its |Im| dots toggle with its Re dots
      traces.push({ x: s.speed, y: rows.map((r) => (r[m] == null ? null : abs ? Math.abs(r[m] as number) : r[m])), ...dot(color), name, showlegend: m === 0 && axis === "y", legendgroup: group, xaxis: axis === "y" ? "x" : "x2", yaxis: axis });
    }
  };
  if (s.closed_loop_real) series(`closed loop (${s.closed_loop_model}): ${s.closed_loop_name}`, s.closed_loop_real, "#2ca02c", "y", "cl");
  series("Whipple", s.whipple_real, "#1f77b4", "y", "w");
  series("ROBI", s.robi_real, "#d62728", "y", "r");
  series("Whipple", s.whipple_imag, "#1f77b4", "y2", "w", true);
  series("ROBI", s.robi_imag, "#d62728", "y2", "r", true);
  // a range that shows the modes, not the castering root's −∞: a robust spread around zero
  const reals = [...s.whipple_real, ...s.robi_real].flat().filter((v): v is number => Number.isFinite(v)).sort((a, b) => a - b);
  const q = (f: number) => reals.length ? reals[Math.floor(f * (reals.length - 1))] : 0;
  const hi = Math.max(q(0.98), 1), lo = Math.max(q(0.01), -3 * Math.max(hi, 4));
  const shapes: object[] = [];
  const annotations: object[] = [];
  const mark = (v: number | null, label: string, row: number) => {
    if (v === null) return;
    shapes.push({ type: "line", xref: "x", yref: "paper", x0: v, x1: v, y0: 0, y1: 1, line: { color: "#2ca02c", width: 1, dash: "dash" } });
    // the two labels on two lines, so that they do not overlap on a narrow screen
    annotations.push({ x: v, y: 1, xref: "x", yref: "paper", yanchor: "bottom", yshift: -12 * row, text: `${label} ${v.toFixed(2)} m/s`, showarrow: false, bgcolor: "rgba(255,255,255,0.8)", font: { size: 10, color: "#2ca02c" } });
  };
  if (s.weave_speed !== null && s.capsize_speed !== null && s.capsize_speed > s.weave_speed) {
    shapes.push({ type: "rect", xref: "x", yref: "paper", x0: s.weave_speed, x1: s.capsize_speed, y0: 0, y1: 1, fillcolor: "#2ca02c", opacity: 0.1, line: { width: 0 } });
  }
  mark(s.weave_speed, "weave", 0);
  mark(s.capsize_speed, "capsize", 1);
  const top = s.speed[s.speed.length - 1];
  for (const m of whippleModes(s)) {
    const y = Math.min(Math.max(m.re, lo), hi);
    annotations.push({ x: top, y, xref: "x", yref: "y", xanchor: "right", text: m.name, showarrow: true, arrowhead: 0, ax: -28, ay: -12, font: { size: 10, color: "#1f77b4" } });
  }
  div.dataset.modes = whippleModes(s).map((m) => m.name).join(",");
  await (await loadPlotly()).react(div, traces, {
    height: 460, margin: { l: 55, r: 10, t: 24, b: 40 }, shapes, annotations,
    grid: { rows: 2, columns: 1, roworder: "top to bottom" },
    legend: { orientation: "h", y: -0.14 },
    xaxis: { anchor: "y", domain: [0, 1], showticklabels: false },
    xaxis2: { anchor: "y2", matches: "x", title: { text: "forward speed v / (m/s) (ROBI: ω = v/R)" } },
    yaxis: { domain: [0.52, 1], title: { text: "Re λ / (1/s)" }, range: [lo - 0.05 * (hi - lo), hi + 0.05 * (hi - lo)], zeroline: true },
    yaxis2: { domain: [0, 0.44], title: { text: "|Im λ| / (rad/s)" }, rangemode: "tozero" },
  }, { responsive: true, displaylogo: false });
}
