// The steady-turn panel: one turn and its stability, and the hands-free circles.
import uPlot from "uplot";
import { api, ApiError, type HandsFreeJson, type TurnJson } from "./api";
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
