// The course panel: pick a course or edit its file, ride it with the path-following controller,
// see the track over the course from above and the run in the 3D view, the course on its ground.
import uPlot from "uplot";
import { api, ApiError, type Cone, type CourseInfo, type CourseRideJson } from "./api";
import { cleanMessage, markInvalid, parseValue } from "./form";
import { corridorEdges } from "./ground";
import { $, page } from "./page";
import { playInView, showRide } from "./player";
import type { CourseGround } from "./scene3d";

/** What the top view draws: the centre line, the corridor, the cones and (once ridden) the
 * rear contact's track at its times. Ground axes, m: x forward at the start, y right. */
interface Ground { name: string; x: number[]; y: number[]; half_width: number; cones: Cone[]; track?: { time: number[]; x: number[]; y: number[]; s: number[]; lateral: number[] } }

const courses = new Map<string, CourseInfo>();
let shown: Ground | null = null;
let plots: uPlot[] = [];

/** The bundled courses (`GET /api/courses`), the file editor, Ride and Play. Hidden if no
 * model turns. */
export async function setupCourses(): Promise<void> {
  const turning = page.models.find((m) => m.capabilities.includes("turns"));
  if (!turning) { $("course-section").hidden = true; return; }
  const sel = $("course-name") as HTMLSelectElement;
  const file = $("course-file") as HTMLTextAreaElement;
  $("course-ride").addEventListener("click", () => rideCourse(turning.kind));
  $("course-play").addEventListener("click", playInView);
  sel.addEventListener("change", () => choose(sel.value));
  file.addEventListener("input", () => {
    const edited = file.value !== courses.get(sel.value)?.toml;
    $("course-edited").textContent = edited ? "edited: Ride rides this file" : "";
    file.classList.remove("invalid");
    file.parentElement!.querySelectorAll(".field-error").forEach((el) => el.remove());
  });
  document.addEventListener("robi:frame", marked);
  let drawnWidth = 0;  // redrawn when the panel's width changes (not its height: the plot's)
  new ResizeObserver(() => {
    const w = $("course-plot").clientWidth;
    if (shown && w !== drawnWidth) { drawnWidth = w; draw(shown); }
  }).observe($("course-plot"));
  for (const c of await api<CourseInfo[]>("/api/courses")) {
    courses.set(c.name, c);
    const opt = new Option(c.name, c.name);
    opt.title = c.description;
    sel.appendChild(opt);
  }
  choose(sel.value);
}

/** Show a bundled course: its file in the editor and its ground from above. */
function choose(name: string): void {
  const c = courses.get(name);
  if (!c) return;
  ($("course-file") as HTMLTextAreaElement).value = c.toml;
  $("course-edited").textContent = "";
  $("course-description").textContent = c.description;
  draw({ name: c.name, x: c.x, y: c.y, half_width: c.half_width, cones: c.cones });
}

async function rideCourse(kind: string): Promise<void> {
  const out = $("course-out");
  const file = $("course-file") as HTMLTextAreaElement;
  const sel = $("course-name") as HTMLSelectElement;
  file.classList.remove("invalid");
  file.parentElement!.querySelectorAll(".field-error").forEach((el) => el.remove());
  out.textContent = "riding…";
  try {
    const leaning = document.body.classList.contains("leaning");
    const chosen = ($("course-actuators") as HTMLSelectElement).value;
    const edited = file.value !== courses.get(sel.value)?.toml;
    const r = await api<CourseRideJson>("/api/course", {
      bicycle: page.form.value, model: kind,
      ...(edited ? { course_toml: file.value } : { course: sel.value }),
      speed: parseValue(($("course-speed") as HTMLInputElement).value),
      actuators: (leaning ? chosen : "steer").split(","), max_frames: 1500,
    });
    const peaks = Object.entries(r.peak_torques).map(([k, v]) => `${k === "rider_lean" || k === "hip" ? "hip" : k} ${v.toFixed(2)} N m`).join(", ");
    const words = `${r.course}: ${r.finished ? "finished" : "did not finish"} (${r.message}); lateral error RMS ${r.lateral_rms.toFixed(3)} m, largest ${r.lateral_max.toFixed(3)} m (corridor ±${r.half_width} m); largest heading error ${(r.heading_max * 180 / Math.PI).toFixed(2)}°; peak torques ${peaks}.`;
    out.textContent = words;
    out.dataset.finished = String(r.finished);
    draw({ name: r.course, x: r.course_x, y: r.course_y, half_width: r.half_width, cones: r.cones, track: { time: r.time, x: r.x, y: r.y, s: r.course_s, lateral: r.lateral_error } });
    if (r.scene) await showIn3D(r, words);
    document.body.dataset.course = String(Number(document.body.dataset.course ?? 0) + 1);
  } catch (e) {
    if (e instanceof ApiError && e.status === 422) {
      const fields = e.fields();
      const inFile = fields.filter((f) => f.loc.includes("course_toml"));
      for (const f of inFile) markInvalid(file, file.parentElement!, cleanMessage(f.msg));
      if (inFile.length) ($("course-file-box") as HTMLDetailsElement).open = true;
      out.textContent = fields.map((f) => {
        const where = f.loc.filter((k) => k !== "body").join("."), msg = cleanMessage(f.msg);
        return msg.startsWith(`${where}:`) ? msg : `${where}: ${msg}`;  // named once
      }).join("\n") || e.message;
    } else {
      out.textContent = e instanceof ApiError ? e.message : String(e);
    }
  }
}

/** The run in the 3D view, the course on the ground under it. */
async function showIn3D(r: CourseRideJson, words: string): Promise<void> {
  await showRide(r.scene!, courseGround(r.course_x, r.course_y, r.half_width, r.cones), "course-play");
  const bar = $("outcome");
  bar.textContent = `Course ${words} Shown in the 3D view: ▶ Play.`;
  bar.className = `outcome ${r.finished ? "" : "fell"}`;
}

/** A course's ground (m, ground axes: y right) in the 3D view's design axes (y left). */
export function courseGround(x: number[], y: number[], halfWidth: number, cones: Cone[]): CourseGround {
  return { x, y: y.map((v) => -v), halfWidth, cones: cones.map((c) => [c.x, -c.y] as [number, number]) };
}

/** The rear contact at the 3D view's frame, on the top view (where the view shows a course). */
function marked(): void {
  if (plots.length) plots[0].redraw(false);
}

function markerAt(): [number, number] | null {
  const v = page.view, track = shown?.track;
  if (!v?.onCourse || !track?.time.length) return null;
  const t = v.time[v.frame] ?? 0;
  let lo = 0, hi = track.time.length - 1;
  while (lo < hi) { const mid = (lo + hi + 1) >> 1; if (track.time[mid] <= t) lo = mid; else hi = mid - 1; }
  return [track.x[lo], track.y[lo]];
}

/** The course and the track seen from above (y to the right drawn downwards, x forward), on
 * equal scales, and the lateral error along the course. */
function draw(g: Ground): void {
  shown = g;
  for (const p of plots) p.destroy();
  plots = [];
  const box = $("course-plot"), under = $("course-error-plot");
  const tracks = g.track ? [{ x: g.track.x, y: g.track.y, colour: "#111", size: 2 }] : [];
  plots.push(topView(box, g, tracks, markerAt));
  const width = Math.max(box.clientWidth || 320, 260);
  (box as unknown as { view: object }).view = { points: g.track?.x.length ?? 0, course: g.x.length, span: Math.max(...g.x, ...(g.track?.x ?? [])) - Math.min(...g.x, ...(g.track?.x ?? [])), name: g.name };
  under.replaceChildren();
  if (g.track) {
    plots.push(new uPlot({
      width, height: 180, legend: { show: false }, scales: { x: { time: false } },
      axes: [{ label: "along the course / m" }, { label: "lateral error / m", size: 70, labelSize: 24 }],
      series: [{}, { stroke: "#111", width: 1.5 }],
    }, [g.track.s, g.track.lateral] as uPlot.AlignedData, under));
  }
}

/** A track drawn over a course: its points (m, ground axes), colour and dot size. */
export interface TopTrack { x: number[]; y: number[]; colour: string; size: number }

/** Draw a course from above at equal scales in ``box``: its centre line (orange), the
 * corridor's edges (grey), the cones and the tracks over it; ``marker`` (optional) a point
 * (m) marked each time the chart is drawn. uPlot draws series against a shared x, so each is
 * drawn as points in the order they go. */
export function topView(box: HTMLElement, g: { x: number[]; y: number[]; half_width: number; cones: Cone[] },
  tracks: TopTrack[], marker?: () => [number, number] | null): uPlot {
  const width = Math.max(box.clientWidth || 320, 260);
  const edges = corridorEdges(g.x, g.y, g.half_width);
  const groups = [{ x: g.x, y: g.y }, ...edges, ...tracks, { x: g.cones.map((c) => c.x), y: g.cones.map((c) => c.y) }];
  const all = groups.flatMap((grp, k) => grp.x.map((x, i) => ({ x, y: grp.y[i], k }))).sort((p, q) => p.x - q.x);
  const data = [all.map((p) => p.x), ...groups.map((_, k) => all.map((p) => (p.k === k ? -p.y : null)))];
  const points = (stroke: string, size: number) => ({ stroke, width: 0, paths: () => null, points: { show: true, size, fill: stroke, stroke } });
  // equal scales: the ranges padded to the plot's aspect, so that a circle looks round, and
  // as tall as the course is wide (within 180-440 px): a straight-ish one is not drawn in a
  // tall empty box
  const xs = all.map((p) => p.x), ys = all.map((p) => -p.y);
  const [x0, x1] = [Math.min(...xs), Math.max(...xs)], [y0, y1] = [Math.min(...ys), Math.max(...ys)];
  const height = Math.round(Math.max(180, Math.min(440, 70 + (width - 90) * Math.max(y1 - y0 + 2, 4) / Math.max(x1 - x0, 1))));
  const perPx = Math.max((x1 - x0) / (width - 90), (y1 - y0) / (height - 70), 1e-3);
  const cx = (x0 + x1) / 2, cy = (y0 + y1) / 2;
  const xr: [number, number] = [cx - (perPx * (width - 90)) / 2, cx + (perPx * (width - 90)) / 2];
  const yr: [number, number] = [cy - (perPx * (height - 70)) / 2, cy + (perPx * (height - 70)) / 2];
  return new uPlot({
    width, height, legend: { show: false }, cursor: { show: false },
    scales: { x: { time: false, range: () => xr }, y: { range: () => yr } },
    axes: [{ label: "x / m (forward at the start)" }, { label: "y / m (right ↓)", size: 64, values: (_u, t) => t.map((v) => String(-v)) }],
    series: [{}, { ...points("#d9480f", 3) }, ...edges.map(() => ({ ...points("#9aa7b4", 2) })),
      ...tracks.map((t) => ({ ...points(t.colour, t.size) })), { ...points("#ff7f0e", 10) }],
    hooks: {
      draw: [(u) => {
        const at = marker?.();
        if (!at) return;
        const ctx = u.ctx, px = u.valToPos(at[0], "x", true), py = u.valToPos(-at[1], "y", true);
        ctx.save();
        ctx.beginPath();
        ctx.arc(px, py, 6 * devicePixelRatio, 0, 2 * Math.PI);
        ctx.fillStyle = "#1f77b4";
        ctx.strokeStyle = "#fff";
        ctx.lineWidth = 2 * devicePixelRatio;
        ctx.fill();
        ctx.stroke();
        ctx.restore();
      }],
    },
  }, data as uPlot.AlignedData, box);
}
