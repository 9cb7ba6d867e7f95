// Linked plots of one or more runs (Plotly): zooming the time axis of one zooms them all.
import type PlotlyType from "plotly.js-basic-dist-min";

// Plotly's basic bundle (scatter, bar, pie: all the plots need), loaded apart (its own chunk), so
// the page is ready before it is parsed; the first plot waits for it, and main.ts asks for it
// as soon as the page is ready.
let plotly: Promise<typeof PlotlyType> | null = null;
export function loadPlotly(): Promise<typeof PlotlyType> {
  plotly ??= import("plotly.js-basic-dist-min").then((m) => m.default);
  return plotly;
}
import type { RunDataJson } from "./api";

interface Panel { title: string; unit: string; series: string[]; perColumn?: boolean; skipZero?: boolean }

const PANELS: Panel[] = [
  { title: "lean", unit: "rad", series: ["lean"] },
  { title: "steer", unit: "rad", series: ["steer"] },
  { title: "wheel rate ω", unit: "rad/s", series: ["wheel_rate"] },  // every model: the driven wheel, positive forward
  { title: "speed", unit: "m/s", series: ["speed"] },
  { title: "lean and steer rates", unit: "rad/s", series: ["lean_rate", "steer_rate"] },
  { title: "rider lean φ (upper body to frame) and its rate", unit: "rad, rad/s", series: ["rider_lean", "rider_lean_rate"] },
  { title: "input torques", unit: "N m", series: ["torque"], perColumn: true, skipZero: true },
  { title: "controller torques", unit: "N m", series: ["control_torque"], perColumn: true, skipZero: true },
  { title: "inertial terms D q̈", unit: "N m", series: ["inertial"], perColumn: true },
  { title: "gravity terms c", unit: "N m", series: ["gravity"], perColumn: true },
  { title: "Coriolis & centrifugal h", unit: "N m", series: ["coriolis"], perColumn: true },
  { title: "energy per part", unit: "J", series: ["kinetic_energy", "potential_energy"], perColumn: true },
  { title: "total energy", unit: "J", series: ["total_energy", "kinetic_energy_total", "potential_energy_total", "spring_energy"] },
  { title: "yaw and pitch", unit: "rad", series: ["yaw", "pitch"] },
];
const COLOURS = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#17becf", "#8c564b", "#e377c2"];
const DASH = ["solid", "dash", "dot", "dashdot"];

export interface PlotRun { name: string; data: RunDataJson }

export class Plots {
  private div: HTMLDivElement;
  private key: HTMLDivElement;  // the overlaid runs' colours
  constructor(root: HTMLElement) {
    this.key = document.createElement("div");
    this.key.id = "run-key";
    this.div = document.createElement("div");
    this.div.id = "plot-grid";
    root.append(this.key, this.div);
  }

  /** One figure of linked subplots (every time axis matches the first: zoom one, zoom all).
   *
   * One style rule everywhere: a single run's curves differ by colour; overlaid runs differ by
   * colour (one per run, named in the key above the plots) and a run's curves in a panel by
   * dash, which the panel's legend names once. Panels of torques that are all zero are left
   * out. */
  async show(runs: PlotRun[]): Promise<void> {
    const present = (p: Panel) => runs.some((r) => p.series.some((s) => s in r.data.variables));
    const nonzero = (p: Panel) => !p.skipZero || runs.some((r) => p.series.some((s) => {
      const v = r.data.variables[s];
      return v !== undefined && (v.values as unknown[]).flat(2).some((x) => x !== 0 && x !== null);
    }));
    const panels = PANELS.filter((p) => present(p) && nonzero(p));
    const rows = Math.ceil(panels.length / 2);
    const gapY = 0.42 / rows, gapX = 0.05;
    const traces: object[] = [];
    const layout: Record<string, unknown> = {
      height: 250 * rows, margin: { l: 55, r: 10, t: 30, b: 36 }, showlegend: true,
      hovermode: "x unified", uirevision: "keep", annotations: [] as object[],
    };
    const overlay = runs.length > 1;
    panels.forEach((panel, k) => {
      const ax = k === 0 ? "" : String(k + 1);
      const row = Math.floor(k / 2), col = k % 2;
      const y1 = 1 - row / rows - 0.1 / rows, y0 = 1 - (row + 1) / rows + gapY - 0.1 / rows;
      const x0 = col / 2 + (col ? gapX : 0), x1 = (col + 1) / 2 - (col ? 0 : gapX);
      layout[`xaxis${ax}`] = { domain: [x0, x1], anchor: `y${ax}`, ...(k ? { matches: "x" } : {}),
        title: { text: row === rows - 1 || k >= panels.length - 2 ? "time t / s" : "", font: { size: 10 } } };
      layout[`yaxis${ax}`] = { domain: [y0, y1], anchor: `x${ax}`, title: { text: panel.unit, font: { size: 10 } } };
      // above the panel, right of its title, one row: the series' names, not over the curves
      layout[`legend${ax}`] = { x: x1, y: y1, xanchor: "right", yanchor: "bottom", orientation: "h", bgcolor: "rgba(255,255,255,0)", font: { size: 9 } };
      (layout.annotations as object[]).push({ text: `<b>${panel.title}</b> / ${panel.unit}`, x: x0, y: y1, xref: "paper", yref: "paper", xanchor: "left", yanchor: "bottom", yshift: 16, showarrow: false, font: { size: 11 } });
      runs.forEach((run, r) => {
        const v = run.data.variables;
        let curve = 0;  // this run's curves in this panel
        const style = () => {
          const line = overlay
            ? { color: COLOURS[r % COLOURS.length], dash: DASH[curve % DASH.length], width: 1.5 }
            : { color: COLOURS[curve % COLOURS.length], dash: "solid", width: 1.5 };
          curve++;
          return line;
        };
        const kind = "scatter";  // SVG: the runs come at most 4,000 samples long (main.ts)
        for (const name of panel.series) {
          const variable = v[name];
          if (!variable) continue;
          // the legend names each dash once (run #1's); the hover says which run: "#2 steer"
          const common = { type: kind, x: run.data.time, mode: "lines", xaxis: `x${ax}`, yaxis: `y${ax}`, legend: `legend${ax}`, showlegend: r === 0 };
          const prefix = overlay ? `#${r + 1} ` : "";
          const add = (label: string, y: unknown) => {
            traces.push({ ...common, y, name: label, line: style(), meta: `${prefix}${label}`,
              hovertemplate: "%{meta}: %{y:.6g}<extra></extra>" });
          };
          if (variable.dims.length === 2) {
            const labels = run.data.labels[variable.dims[1]] ?? [];
            labels.forEach((label, j) => add(`${name.replace("_energy", "")} ${label}`,
              (variable.values as (number | null)[][]).map((rowv) => rowv[j])));
          } else {
            add(name, variable.values);
          }
        }
      });
    });
    this.div.dataset.panels = panels.map((p) => p.title).join("|");
    this.key.replaceChildren(...(overlay ? runs.map((run, r) => {
      const item = document.createElement("span");
      item.className = "run-key";
      item.style.color = COLOURS[r % COLOURS.length];
      item.textContent = `— #${r + 1} ${run.name}`;
      return item;
    }) : []));
    await (await loadPlotly()).react(this.div, traces, layout, { responsive: true, displaylogo: false });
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
