// The course panel: a course ridden by the path-following controller, its track from above.
import uPlot from "uplot";
import { api, ApiError, type CourseInfo, type CourseRideJson } from "./api";
import { parseValue } from "./form";
import { $, page } from "./page";

/** The bundled courses (`GET /api/courses`), the Ride button. Hidden if no model turns. */
export async function setupCourses(): Promise<void> {
  const turning = page.models.find((m) => m.capabilities.includes("turns"));
  if (!turning) { $("course-section").hidden = true; return; }
  const sel = $("course-name") as HTMLSelectElement;
  for (const c of await api<CourseInfo[]>("/api/courses")) {
    const opt = new Option(c.name, c.name);
    opt.title = c.description;
    sel.appendChild(opt);
  }
  $("course-ride").addEventListener("click", () => rideCourse(turning.kind));
}

let plots: uPlot[] = [];

async function rideCourse(kind: string): Promise<void> {
  const out = $("course-out");
  out.textContent = "riding…";
  try {
    const leaning = document.body.classList.contains("leaning");
    const chosen = ($("course-actuators") as HTMLSelectElement).value;
    const r = await api<CourseRideJson>("/api/course", {
      bicycle: page.form.value, model: kind, course: ($("course-name") as HTMLSelectElement).value,
      speed: parseValue(($("course-speed") as HTMLInputElement).value),
      actuators: (leaning ? chosen : "steer").split(","),
    });
    const peaks = Object.entries(r.peak_torques).map(([k, v]) => `${k === "rider_lean" || k === "hip" ? "hip" : k} ${v.toFixed(2)} N m`).join(", ");
    out.textContent = `${r.course}: ${r.finished ? "finished" : "did not finish"} (${r.message}); lateral error RMS ${r.lateral_rms.toFixed(3)} m, largest ${r.lateral_max.toFixed(3)} m (corridor ±${r.half_width} m); largest heading error ${(r.heading_max * 180 / Math.PI).toFixed(2)}°; peak torques ${peaks}.`;
    out.dataset.finished = String(r.finished);
    draw(r);
    document.body.dataset.course = String(Number(document.body.dataset.course ?? 0) + 1);
  } catch (e) {
    out.textContent = e instanceof ApiError ? e.fields().map((f) => `${f.loc.join(".")}: ${f.msg}`).join("\n") || e.message : String(e);
  }
}

/** The track over the course seen from above (y to the right drawn downwards, x forward), and
 * the lateral error along the course. uPlot draws series against a shared x, so the course
 * and the track are each drawn as points in the order they go. */
function draw(r: CourseRideJson): void {
  for (const p of plots) p.destroy();
  const box = $("course-plot"), under = $("course-error-plot");
  const width = Math.max(box.clientWidth || 320, 260);
  // one x axis for all three: the course, the track and the cones, each a series of points
  const groups = [{ x: r.course_x, y: r.course_y }, { x: r.x, y: r.y }, { x: r.cones.map((c) => c.x), y: r.cones.map((c) => c.y) }];
  const all = groups.flatMap((g, k) => g.x.map((x, i) => ({ x, y: g.y[i], k }))).sort((p, q) => p.x - q.x);
  const data = [all.map((p) => p.x), ...groups.map((_, k) => all.map((p) => (p.k === k ? -p.y : null)))];
  const points = (stroke: string, size: number) => ({ stroke, width: 0, paths: () => null, points: { show: true, size, fill: stroke, stroke } });
  const spanX = all.length ? all[all.length - 1].x - all[0].x : 0;
  const height = Math.max(160, Math.min(420, width * 0.5));
  const top = new uPlot({
    width, height, legend: { show: false }, scales: { x: { time: false } },
    axes: [{ label: "x / m (forward at the start)" }, { label: "y / m (right ↓)", size: 64, values: (_u, t) => t.map((v) => String(-v)) }],
    series: [{}, { ...points("#bbb", 6) }, { ...points("#111", 2) }, { ...points("#ff7f0e", 9) }],
  }, data as uPlot.AlignedData, box);
  const err = new uPlot({
    width, height: 160, legend: { show: false }, scales: { x: { time: false } },
    axes: [{ label: "along the course / m" }, { label: "lateral error / m", size: 64 }],
    series: [{}, { stroke: "#111", width: 1.5 }],
  }, [r.course_s, r.lateral_error] as uPlot.AlignedData, under);
  plots = [top, err];
  (box as unknown as { view: object }).view = { points: r.x.length, span: spanX };
}
