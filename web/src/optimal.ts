// The optimal-manoeuvre panel: the least-effort lane change or course ride (POST /api/optimal,
// a job polled for its iterations), its track from above beside the controller's, its torques,
// and the ride played in the 3D view.
import uPlot from "uplot";
import { api, ApiError, type OptimalJobJson, type OptimalResultJson } from "./api";
import { cleanMessage, parseValue } from "./form";
import { $, page } from "./page";
import { playInView, showRide } from "./player";
import { courseGround, topView } from "./courses";

let plots: uPlot[] = [];
let job: string | null = null;

/** The model that has the equations (the registry's ``optimal``); hidden if none has. */
export function setupOptimal(): void {
  const able = page.models.find((m) => m.capabilities.includes("optimal"));
  if (!able) { $("optimal-section").hidden = true; return; }
  const what = $("optimal-what") as HTMLSelectElement;
  const lane = () => document.querySelectorAll<HTMLElement>(".optimal-lane").forEach((el) => { el.hidden = what.value !== "lane-change"; });
  what.addEventListener("change", lane);
  lane();
  $("optimal-solve").addEventListener("click", () => solve(able.kind));
  $("optimal-cancel").addEventListener("click", () => { if (job) api(`/api/optimal/${job}/cancel`, {}); });
  $("optimal-play").addEventListener("click", playInView);
}

async function solve(kind: string): Promise<void> {
  const out = $("optimal-out");
  const leaning = document.body.classList.contains("leaning");
  const steerBy = ($("optimal-actuators") as HTMLSelectElement).value;
  const what = ($("optimal-what") as HTMLSelectElement).value;
  const body: Record<string, unknown> = {
    bicycle: page.form.value, model: kind, speed: parseValue(($("optimal-speed") as HTMLInputElement).value),
    actuators: (leaning ? steerBy : "steer").split(","), max_frames: 1000,
  };
  if (what === "lane-change") {
    Object.assign(body, { manoeuvre: "lane-change", offset: parseValue(($("optimal-offset") as HTMLInputElement).value), duration: parseValue(($("optimal-duration") as HTMLInputElement).value) });
  } else {  // the course chosen in the course panel, or its file as edited there
    const file = ($("course-file") as HTMLTextAreaElement).value;
    const edited = $("course-edited").textContent !== "";
    Object.assign(body, { manoeuvre: "course", ...(edited ? { course_toml: file } : { course: ($("course-name") as HTMLSelectElement).value }) });
  }
  out.textContent = "queued…";
  ($("optimal-solve") as HTMLButtonElement).disabled = true;
  ($("optimal-cancel") as HTMLButtonElement).disabled = false;
  try {
    let j = await api<OptimalJobJson>("/api/optimal", body);
    job = j.id;
    while (j.status === "queued" || j.status === "running") {
      out.textContent = j.status === "queued" ? "queued…" : `iteration ${j.iteration}: J = ${j.cost?.toPrecision(6) ?? "—"} N² m² s, constraint violation ${j.violation?.toExponential(1) ?? "—"}`;
      await new Promise((r) => setTimeout(r, 250));
      j = await api<OptimalJobJson>(`/api/optimal/${j.id}`);
    }
    const r = j.result;
    if (!r) { out.textContent = `${j.status}: ${j.message}`; return; }
    const peaks = Object.entries(r.torques).map(([k, v]) => `${k === "rider_lean" ? "hip" : k} ${Math.max(...v.map(Math.abs)).toFixed(3)} N m`).join(", ");
    out.textContent = `${j.status === "cancelled" ? "cancelled: " : ""}${r.message}; peak torques ${peaks}; the optimal torques replayed through the simulator stay within ${r.replay_error.toExponential(1)} of the nodes.`;
    out.dataset.success = String(r.success);
    draw(r);
    if (r.scene) await showIn3D(r);
    document.body.dataset.optimal = String(Number(document.body.dataset.optimal ?? 0) + 1);
  } catch (e) {
    out.textContent = e instanceof ApiError ? e.fields().map((f) => `${f.loc.join(".")}: ${cleanMessage(f.msg)}`).join("\n") || e.message : String(e);
  } finally {
    job = null;
    ($("optimal-solve") as HTMLButtonElement).disabled = false;
    ($("optimal-cancel") as HTMLButtonElement).disabled = true;
  }
}

/** The ride in the 3D view: the course on the ground, or the optimal track drawn there. */
async function showIn3D(r: OptimalResultJson): Promise<void> {
  const ground = r.course_x.length > 1
    ? courseGround(r.course_x, r.course_y, r.half_width ?? 0, r.cones)
    : courseGround(r.x, r.y, 0, []);
  await showRide(r.scene!, ground, "optimal-play");
  $("outcome").textContent = `Optimal manoeuvre: ${r.message}. Shown in the 3D view: ▶ Play.`;
  $("outcome").className = "outcome";
}

/** From above: the course with its corridor and cones, the controller's track (grey) and
 * the optimal one (blue); below, the torques against time. */
function draw(r: OptimalResultJson): void {
  for (const p of plots) p.destroy();
  plots = [];
  const box = $("optimal-plot"), under = $("optimal-torque-plot");
  const width = Math.max(box.clientWidth || 320, 260);
  const ground = r.course_x.length > 1
    ? { x: r.course_x, y: r.course_y, half_width: r.half_width ?? 0, cones: r.cones }
    : { x: [], y: [], half_width: 0, cones: [] };
  plots.push(topView(box, ground, [{ x: r.controller_x, y: r.controller_y, colour: "#7f8c99", size: 2 },
    { x: r.x, y: r.y, colour: "#1f77b4", size: 4 }]));
  const names = Object.keys(r.torques);
  const colours: Record<string, string> = { steer: "#1f77b4", rider_lean: "#2ca02c", wheel: "#9467bd" };
  plots.push(new uPlot({
    width, height: 200, scales: { x: { time: false } }, legend: { live: false },
    axes: [{ label: "time / s" }, { label: "torque / (N m)", size: 64 }],
    series: [{}, ...names.map((k) => ({ label: k === "rider_lean" ? "hip" : k, stroke: colours[k] ?? "#111", width: 1.5 }))],
  }, [r.time, ...names.map((k) => r.torques[k])] as uPlot.AlignedData, under));
  (box as unknown as { view: object }).view = { nodes: r.x.length, controller: r.controller_x.length, course: r.course_x.length };
}
