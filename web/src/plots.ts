// Linked plots of one or more runs (Plotly): zooming the time axis of one zooms them all.
import Plotly from "plotly.js-dist-min";
import type { RunDataJson } from "./api";

interface Panel { title: string; unit: string; series: string[]; perColumn?: boolean; }

const PANELS: Panel[] = [
  { title: "lean", unit: "rad", series: ["lean"] },
  { title: "steer", unit: "rad", series: ["steer"] },
  { title: "wheel rate ω", unit: "rad/s", series: ["wheel_rate"] },  // every model: the driven wheel, positive forward
  { title: "speed", unit: "m/s", series: ["speed"] },
  { title: "lean and steer rates", unit: "rad/s", series: ["lean_rate", "steer_rate"] },
  { title: "rider lean φ (upper body to frame) and its rate", unit: "rad, rad/s", series: ["rider_lean", "rider_lean_rate"] },
  { title: "input torques", unit: "N m", series: ["torque"], perColumn: true },
  { title: "controller torques", unit: "N m", series: ["control_torque"], perColumn: true },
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
  constructor(root: HTMLElement) {
    this.div = document.createElement("div");
    this.div.id = "plot-grid";
    root.appendChild(this.div);
  }

  /** One figure of linked subplots (every time axis matches the first: zoom one, zoom all). */
  async show(runs: PlotRun[]): Promise<void> {
    const panels = PANELS.filter((p) => runs.some((r) => p.series.some((s) => s in r.data.variables)));
    const rows = Math.ceil(panels.length / 2);
    const gapY = 0.35 / rows, gapX = 0.04;
    const traces: object[] = [];
    const layout: Record<string, unknown> = {
      height: 230 * rows, margin: { l: 55, r: 10, t: 24, b: 36 }, showlegend: true,
      hovermode: "x unified", uirevision: "keep", annotations: [] as object[],
    };
    panels.forEach((panel, k) => {
      const ax = k === 0 ? "" : String(k + 1);
      const row = Math.floor(k / 2), col = k % 2;
      const y1 = 1 - row / rows, y0 = 1 - (row + 1) / rows + gapY;
      const x0 = col / 2 + (col ? gapX : 0), x1 = (col + 1) / 2 - (col ? 0 : gapX);
      layout[`xaxis${ax}`] = { domain: [x0, x1], anchor: `y${ax}`, ...(k ? { matches: "x" } : {}),
        title: { text: row === rows - 1 || k >= panels.length - 2 ? "time t / s" : "", font: { size: 10 } } };
      layout[`yaxis${ax}`] = { domain: [y0, y1], anchor: `x${ax}`, title: { text: panel.unit, font: { size: 10 } } };
      layout[`legend${ax}`] = { x: x1, y: y1, xanchor: "right", yanchor: "top", bgcolor: "rgba(255,255,255,0.65)", font: { size: 9 } };
      (layout.annotations as object[]).push({ text: `<b>${panel.title}</b> / ${panel.unit}`, x: (x0 + x1) / 2, y: y1, xref: "paper", yref: "paper", yanchor: "bottom", showarrow: false, font: { size: 11 } });
      runs.forEach((run, r) => {
        const v = run.data.variables;
        let s = 0;
        for (const name of panel.series) {
          const variable = v[name];
          if (!variable) continue;
          const common = { x: run.data.time, mode: "lines", xaxis: `x${ax}`, yaxis: `y${ax}`, legend: `legend${ax}` };
          const prefix = runs.length > 1 ? `${run.name}: ` : "";
          if (variable.dims.length === 2) {
            const labels = run.data.labels[variable.dims[1]] ?? [];
            labels.forEach((label, j) => {
              traces.push({ ...common, y: (variable.values as (number | null)[][]).map((rowv) => rowv[j]),
                name: `${prefix}${name.replace("_energy", "")} ${label}`,
                line: { color: COLOURS[(j + 3 * s) % COLOURS.length], dash: DASH[r % DASH.length], width: 1.5 } });
            });
          } else {
            traces.push({ ...common, y: variable.values, name: `${prefix}${name}`,
              line: { color: COLOURS[(runs.length > 1 ? r : s) % COLOURS.length], dash: runs.length > 1 ? "solid" : DASH[s % DASH.length], width: 1.5 } });
          }
          s++;
        }
      });
    });
    this.div.dataset.panels = panels.map((p) => p.title).join("|");
    await Plotly.react(this.div, traces, layout, { responsive: true, displaylogo: false });
  }
}

export async function plotStability(div: HTMLElement, s: { speed: number[]; robi_real: number[][]; whipple_real: number[][]; whipple_imag: number[][]; robi_imag: number[][]; weave_speed: number | null; capsize_speed: number | null; closed_loop_real?: (number | null)[][]; closed_loop_name?: string; closed_loop_model?: string }): Promise<void> {
  const traces: object[] = [];
  if (s.closed_loop_real) {
    for (let m = 0; m < 5; m++) {
      traces.push({ x: s.speed, y: s.closed_loop_real.map((r) => r[m]), mode: "markers", marker: { size: 3, color: "#2ca02c", symbol: "diamond" }, name: `closed loop (${s.closed_loop_model}): ${s.closed_loop_name} Re λ`, showlegend: m === 0, legendgroup: "cl" });
    }
  }
  for (let m = 0; m < 4; m++) {
    traces.push({ x: s.speed, y: s.robi_real.map((r) => r[m]), mode: "markers", marker: { size: 3, color: "#d62728" }, name: "ROBI Re λ", showlegend: m === 0, legendgroup: "rr" });
    traces.push({ x: s.speed, y: s.whipple_real.map((r) => r[m]), mode: "markers", marker: { size: 3, color: "#1f77b4" }, name: "Whipple Re λ", showlegend: m === 0, legendgroup: "wr" });
    traces.push({ x: s.speed, y: s.whipple_imag.map((r) => Math.abs(r[m] ?? 0)), mode: "markers", marker: { size: 2, color: "#9ecae1" }, name: "Whipple |Im λ|", showlegend: m === 0, legendgroup: "wi" });
    traces.push({ x: s.speed, y: s.robi_imag.map((r) => Math.abs(r[m] ?? 0)), mode: "markers", marker: { size: 2, color: "#fcae91" }, name: "ROBI |Im λ|", showlegend: m === 0, legendgroup: "ri" });
  }
  const shapes = s.weave_speed !== null && s.capsize_speed !== null && s.capsize_speed > s.weave_speed
    ? [{ type: "rect", xref: "x", yref: "paper", x0: s.weave_speed, x1: s.capsize_speed, y0: 0, y1: 1, fillcolor: "#2ca02c", opacity: 0.12, line: { width: 0 } }] : [];
  await Plotly.react(div, traces, {
    height: 320, margin: { l: 50, r: 10, t: 10, b: 40 }, shapes,
    xaxis: { title: { text: "forward speed v / (m/s) (ROBI: ω = v/R)" } },
    yaxis: { title: { text: "eigenvalue / (1/s)" }, range: [-15, 15] },
  }, { responsive: true, displaylogo: false });
}
