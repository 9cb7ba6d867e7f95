// The steady-turn panel: one turn and its stability, and the hands-free circles.
import uPlot from "uplot";
import { api, ApiError, type HandsFreeJson, type TurnJson, type TurnMapJson } from "./api";
import { parseValue } from "./form";
import { $, page } from "./page";

const DEG = 180 / Math.PI;

/** The models that turn (the registry's capability), the buttons. Hidden if none turns. */
export function setupTurns(): void {
  const sel = $("turn-model") as HTMLSelectElement;
  for (const m of page.models.filter((m) => m.capabilities.includes("turns"))) sel.appendChild(new Option(m.title, m.kind));
  if (!sel.options.length) { $("turn-section").hidden = true; return; }
  $("turn-solve").addEventListener("click", solveTurn);
  $("turn-branch").addEventListener("click", drawBranch);
  $("map-draw").addEventListener("click", drawMap);
  for (const id of ["turn-speed", "turn-lean"]) $(id).addEventListener("keydown", (e) => { if (e.key === "Enter") solveTurn(); });
}

function fail(out: HTMLElement, e: unknown): void {
  out.textContent = e instanceof ApiError ? e.fields().map((f) => `${f.loc.join(".")}: ${f.msg}`).join("\n") || e.message : String(e);
  out.dataset.stable = "";
}

const fixed = (v: number | null, digits: number) => (v == null ? "—" : v.toFixed(digits));

/** Solve the turn of the speed and lean typed, and say it in words and numbers. */
async function solveTurn(): Promise<void> {
  const out = $("turn-out");
  out.textContent = "solving…";
  try {
    const lean = parseValue(($("turn-lean") as HTMLInputElement).value);
    const t = await api<TurnJson>("/api/turn", {
      bicycle: page.form.value, model: ($("turn-model") as HTMLSelectElement).value,
      speed: parseValue(($("turn-speed") as HTMLInputElement).value),
      lean: typeof lean === "number" ? lean / DEG : lean,
    });
    const ev = t.eigenvalues.real.map((r, i) => {
      const im = t.eigenvalues.imag[i] ?? 0;
      return `${fixed(r, 3)}${im ? `${im > 0 ? "+" : ""}${fixed(im, 3)}i` : ""}`;
    });
    const rider = t.rider_lean == null ? "" : `\nrider lean ${fixed(t.rider_lean * DEG, 3)}° on the frame, hip torque ${fixed(t.hip_torque, 3)} N m`;
    out.textContent =
      `steer ${(t.steer * DEG).toFixed(3)}°, steer torque ${t.steer_torque.toFixed(4)} N m (${t.steer_torque < 0 ? "out of the turn" : "into the turn"})\n` +
      `radius ${fixed(t.radius, 3)} m, yaw rate ${(t.yaw_rate * DEG).toFixed(3)} °/s, lateral acceleration ${t.lateral_acceleration.toFixed(3)} m/s², pitch ${(t.pitch * DEG).toFixed(3)}°` +
      rider +
      `\neigenvalues about the turn / (1/s): ${ev.join(", ")}\n${t.stable ? "a stable turn (every real part negative)" : "an unstable turn (a real part positive)"}`;
    out.dataset.stable = String(t.stable);
    document.body.dataset.turn = String(Number(document.body.dataset.turn ?? 0) + 1);
  } catch (e) { fail(out, e); }
}

let branchPlot: uPlot | null = null;

/** The hands-free branch: lean (°) against speed, the folds marked. */
async function drawBranch(): Promise<void> {
  const said = $("turn-branch-out");
  said.textContent = "following the hands-free circles…";
  try {
    const b = await api<HandsFreeJson>("/api/turn/hands-free", { bicycle: page.form.value, model: ($("turn-model") as HTMLSelectElement).value });
    const order = b.speed.map((_, i) => i).sort((i, j) => b.speed[i] - b.speed[j]);
    const folds = new Set(b.folds);
    const data: uPlot.AlignedData = [order.map((i) => b.speed[i]), order.map((i) => b.lean[i] * DEG), order.map((i) => (folds.has(i) ? b.lean[i] * DEG : null))];
    const div = $("turn-plot");
    branchPlot?.destroy();
    const width = Math.max(div.clientWidth || 300, 260);
    branchPlot = new uPlot({
      width, height: 240, legend: { show: false },
      scales: { x: { time: false } },
      axes: [{ label: "forward speed v / (m/s)" }, { label: "lean / (°)", size: 52 }],
      series: [{}, { stroke: "#333", width: 0, paths: () => null, points: { show: true, size: 3, fill: "#333", stroke: "#333" } },
        { stroke: "#d62728", width: 0, paths: () => null, points: { show: true, size: 9, fill: "#d62728", stroke: "#d62728" } }],
    }, data, div);
    said.textContent = `Hands-free circles leave straight running at ${b.start_speed.toFixed(3)} m/s; ` +
      (b.folds.length ? `the branch folds back at a lean of ${b.folds.map((k) => (b.lean[k] * DEG).toFixed(2)).join(", ")}° (red): below it every lean has two circles, a wide fast one and a tight slow one; ` : "") +
      `${b.lean.length} points; ${b.stopped}; ${b.growth_rate.filter((g) => g != null && g < 0).length} of them stable (every real part about the circle negative).`;
    document.body.dataset.branch = String(b.lean.length);
  } catch (e) { fail(said, e); }
}

let mapPlot: uPlot | null = null;
const COLOURS = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#17becf", "#7f7f7f", "#bcbd22", "#111111", "#aec7e8"];

/** The steer-torque map: torque against speed per lean, stable solid, unstable dashed, the
 * reversal speeds dotted on the zero line. */
async function drawMap(): Promise<void> {
  const said = $("map-out");
  said.textContent = "solving the steady turns…";
  try {
    const leans = ($("map-leans") as HTMLInputElement).value.split(",").map((t) => t.trim()).filter((t) => t).map((t) => {
      const v = parseValue(t);
      return typeof v === "number" ? v / DEG : v;
    });
    const rider = ($("map-rider") as HTMLSelectElement).value;
    const leaning = document.body.classList.contains("leaning");
    const m = await api<TurnMapJson>("/api/turn/map", {
      bicycle: page.form.value, model: ($("turn-model") as HTMLSelectElement).value,
      speed_min: parseValue(($("map-vmin") as HTMLInputElement).value),
      speed_max: parseValue(($("map-vmax") as HTMLInputElement).value), speeds: 91, leans,
      ...(leaning && rider ? { into_turn: Number(rider) / DEG } : {}),
    });
    const series: uPlot.Series[] = [{}];
    const data: (number | null)[][] = [m.speed];
    m.lean.forEach((lean, j) => {
      const colour = COLOURS[j % COLOURS.length], torque = m.steer_torque[j], growth = m.growth_rate[j];
      // each point on the stable or the unstable line; a point where it changes on both
      const stable = torque.map((t, i) => (t != null && growth[i] != null && growth[i]! < 0 ? t : null));
      const unstable = torque.map((t, i) => (t != null && !(growth[i] != null && growth[i]! < 0) ? t : null));
      for (let i = 1; i < torque.length; i++) {
        if (stable[i] != null && unstable[i - 1] != null) unstable[i] = stable[i];
        if (unstable[i] != null && stable[i - 1] != null) stable[i] = unstable[i];
      }
      data.push(stable, unstable);
      const label = `${(lean * DEG).toFixed(1)}°`;
      series.push({ label, stroke: colour, width: 2 }, { label: `${label} unstable`, stroke: colour, width: 1.5, dash: [6, 4] });
    });
    const div = $("map-plot");
    mapPlot?.destroy();
    const width = Math.max(div.clientWidth || 300, 260);
    mapPlot = new uPlot({
      width, height: 300, scales: { x: { time: false } }, legend: { live: false },
      axes: [{ label: "forward speed v / (m/s)" }, { label: "steer torque / (N m)", size: 60 }],
      series,
      hooks: {
        draw: [(u) => {  // the zero line and each lean's reversal speed on it
          const ctx = u.ctx, y0 = u.valToPos(0, "y", true);
          ctx.save();
          ctx.strokeStyle = "#888";
          ctx.lineWidth = devicePixelRatio;
          ctx.beginPath();
          ctx.moveTo(u.bbox.left, y0);
          ctx.lineTo(u.bbox.left + u.bbox.width, y0);
          ctx.stroke();
          m.reversal_speed.forEach((v, j) => {
            if (v == null) return;
            ctx.beginPath();
            ctx.arc(u.valToPos(v, "x", true), y0, 5 * devicePixelRatio, 0, 2 * Math.PI);
            ctx.fillStyle = COLOURS[j % COLOURS.length];
            ctx.fill();
          });
          ctx.restore();
        }],
      },
    }, data as uPlot.AlignedData, div);
    const reversals = m.lean.map((lean, j) => `${(lean * DEG).toFixed(1)}°: ${m.reversal_speed[j] == null ? "none in the range" : `${m.reversal_speed[j]!.toFixed(3)} m/s`}`);
    said.textContent = `The steer torque reverses at ${reversals.join("; ")}.` + (m.failed ? ` ${m.failed} of the ${m.speed.length * m.lean.length} turns have no solution (gaps).` : "");
    document.body.dataset.map = String(Number(document.body.dataset.map ?? 0) + 1);
  } catch (e) { fail(said, e); }
}
