// ROBI's page: edit a bicycle, run it, see the plots and the bicycle move.
import "./style.css";
import { api, ApiError, runData as fetchRunData, type ModelInfo, type Properties, type RunData, type RunRow, type SceneJson, type StabilityJson } from "./api";
import { cleanMessage, markInvalid, parseValue, SchemaForm } from "./form";
import { Plots, plotStability, type PlotRun } from "./plots";
import type { View3D } from "./view3d";

const $ = <T extends HTMLElement>(id: string) => document.getElementById(id) as T;
interface Preset { name: string; description?: string; group?: string; available?: boolean; reason?: string }

const state = {
  active: null as string | null,
  overlay: new Set<string>(),
  data: new Map<string, RunData>(),
  runs: [] as RunRow[],
  running: null as string | null,
  playing: false,
  showingRun: false,
  plotted: 0,
  ended: 0,
};

// the page's first questions go out before anything else is built (the answers come meanwhile)
const starting = Promise.all([api<Preset[]>("/api/presets"), api<Record<string, unknown>>("/api/schema/bicycle"), api<ModelInfo[]>("/api/models")]);
// the registered models (robi.models), as the server lists them; the chosen one's start field
let models: ModelInfo[] = [];
const startValues: Record<string, string> = {};  // what was typed in each start field (by name)
// the 3D view draws in a worker (three.js, most of the page's script, is loaded there, and its
// WebGL context and shaders, 0.4-0.5 s in software GL, are made there); it is made once the
// page is usable, so that the worker's start does not compete with the form's
let view: View3D | null = null;
let restParts: Parameters<View3D["setParts"]> | null = null;  // the bicycle at rest, meanwhile
let pageUsable: () => void = () => undefined;
const usable = new Promise<void>((resolve) => { pageUsable = resolve; });
const viewModule = import("./view3d");
const viewReady: Promise<View3D> = usable.then(() => viewModule).then((m) => {
  view = new m.View3D($("view3d"));
  if (restParts) view.setParts(...restParts);
  return view;
});
const plots = new Plots($("plots"));
let form: SchemaForm;
(window as unknown as { robi: unknown }).robi = { state, get view() { return view; } };

function debounce(fn: () => void, ms: number): () => void {
  let t: number | undefined;
  return () => { clearTimeout(t); t = window.setTimeout(fn, ms); };
}

// ------------------------------------------------------------------ eigenvalues ------------
let stabilityRound = 0;

/** Eigenvalues against speed of the bicycle being edited (the latest answer wins). */
async function computeStability(): Promise<void> {
  const round = ++stabilityRound;
  $("sweep-status").textContent = "computing…";
  try {
    const s = await api<StabilityJson>("/api/stability", { bicycle: form.value, speed_max: parseValue(($("sweep-vmax") as HTMLInputElement).value), points: 300, controller: controllerSpec(), model: ($("model") as HTMLSelectElement).value });
    if (round !== stabilityRound) return;  // an edit came since: its answer is on the way
    plotStability($("sweep-plot"), s);
    $("sweep-status").textContent = stabilityText(s);
    $("sweep-explanation").textContent = s.explanation;
    document.body.dataset.stability = String(Number(document.body.dataset.stability ?? 0) + 1);
  } catch (e) {
    if (round !== stabilityRound) return;
    $("sweep-status").textContent = e instanceof ApiError ? e.fields().map((f) => `${f.loc.join(".")}: ${f.msg}`).join("; ") || e.message : String(e);
  }
  document.body.dataset.stabilityPending = "0";  // the latest asked for is shown (tests wait)
}
/** Each model's self-stable ranges in words, the stable first ("… (shaded)"). */
function stabilityText(s: StabilityJson): string {
  const said = s.models.map((m) => m.stable.length
    ? `${m.title}: self-stable ${m.stable.map((r) => `from ${r.from.toFixed(3)} to ${r.to.toFixed(3)} m/s`).join(" and ")} (shaded)`
    : `${m.title}: not self-stable in this range`);
  return said.sort((a, b) => Number(b.includes("(shaded)")) - Number(a.includes("(shaded)"))).join("; ");
}
// live: recomputed a moment after the bicycle (valid again) or the top speed changes
const stabilityLater = debounce(computeStability, 400);
function stabilitySoon(): void {
  document.body.dataset.stabilityPending = "1";
  stabilityLater();
}

let drawingRound = 0;

/** The side and top views of the bicycle being edited (SVG drawn by the library). */
async function redraw(): Promise<void> {
  const round = ++drawingRound;
  try {
    const svg = await api<string>("/api/bicycle/drawing", { bicycle: form.value });
    if (round !== drawingRound) return;
    ($("drawing") as HTMLImageElement).src = `data:image/svg+xml;charset=utf-8,${encodeURIComponent(svg)}`;
    document.body.dataset.drawn = String(Number(document.body.dataset.drawn ?? 0) + 1);
  } catch { /* the bicycle's own errors are shown beside its fields */ }
}
const redrawSoon = debounce(redraw, 600);

// ------------------------------------------------------------------ bicycle ----------------
async function refreshProperties(): Promise<void> {
  markLeaning();
  const err = $("bicycle-error");
  try {
    const p = await api<Properties>("/api/bicycle/properties", { bicycle: form.value });
    form.showErrors([]);
    err.textContent = "";
    const body = $("links").querySelector("tbody")!;
    body.replaceChildren(...p.links.map((l) => {
      const tr = document.createElement("tr");
      const I = l.inertia;
      tr.innerHTML = `<td>${l.name.replace("_", " ")}</td><td data-mass="${l.name}">${l.mass.toFixed(3)}</td>` +
        `<td>${l.com_design.map((v) => v.toFixed(3)).join(", ")}</td><td>${[I[0][0], I[1][1], I[2][2]].map((v) => v.toFixed(4)).join(", ")}</td>`;
      return tr;
    }));
    const total = document.createElement("tr");
    total.innerHTML = `<td><b>total</b></td><td data-mass="total"><b>${p.total_mass.toFixed(3)}</b></td><td colspan="2">${p.rider_mass ? `rider ${p.rider_mass.toFixed(2)} kg included` : "no rider"}</td>`;
    body.appendChild(total);
    if (!state.showingRun) {
      restParts = [p.scene, p.ties ?? []];
      view?.setParts(...restParts);
    }
    document.body.dataset.bicycleOk = "1";
    markStale(false);
    stabilitySoon();
    redrawSoon();
  } catch (e) {
    document.body.dataset.bicycleOk = "0";
    markStale(true);
    if (e instanceof ApiError && e.status === 422) {
      const left = form.showErrors(e.fields());
      err.textContent = left.join("\n");
    } else {
      err.textContent = String(e);
    }
  }
}
const refreshSoon = debounce(refreshProperties, 120);

/** A rider with a hip hinge leans: show its start and torque in the run panel. */
function markLeaning(): void {
  document.body.classList.toggle("leaning", Boolean(form?.value?.rider?.hinge));
}

/** Every change of the bicycle: the leaning rider's fields at once, its properties soon. */
function propertiesSoon(): void {
  markLeaning();
  refreshSoon();
}

/** The links table and the 3D view show the last valid bicycle: say so while it is invalid. */
function markStale(stale: boolean): void {
  $("links").classList.toggle("stale", stale);
  $("view3d").classList.toggle("stale", stale && !state.showingRun);
  ($("stale-note") as HTMLElement).hidden = !stale;
}

/** Refuse a run of an invalid bicycle beside the Run button: each bad field a link to it. */
function refuseInvalidBicycle(): boolean {
  if (document.body.dataset.bicycleOk !== "0") return false;
  const box = $("run-error");
  box.replaceChildren(document.createTextNode("Not run: the bicycle has invalid fields: "));
  const bad = [...document.querySelectorAll<HTMLElement>("#form .invalid")];
  bad.forEach((el, k) => {
    const a = document.createElement("a");
    a.textContent = el.dataset.path ?? el.getAttribute("aria-label") ?? "a field";
    a.dataset.field = el.dataset.path ?? "";
    a.addEventListener("click", () => {
      // open every closed section around it (a link of the advanced section sits two deep)
      for (let f = el.closest("fieldset.collapsed"); f; f = f.parentElement?.closest("fieldset.collapsed") ?? null) {
        f.classList.remove("collapsed");
      }
      el.scrollIntoView({ block: "center" });
      (el as HTMLInputElement).focus();
    });
    box.append(a, document.createTextNode(k < bad.length - 1 ? ", " : "."));
  });
  if (!bad.length) box.append(document.createTextNode($("bicycle-error").textContent || "see the bicycle panel."));
  return true;
}

/** The outcome of the run, in words, beside the plots. */
function showOutcome(row: RunRow): void {
  const out = $("outcome");
  const s = row.summary as { t_last?: number; t_event?: number | null } | undefined;
  const fell = s?.t_event !== undefined && s?.t_event !== null;
  const until = s?.t_last !== undefined ? ` Simulated to t = ${s.t_last.toFixed(3)} s.` : "";
  out.textContent = `${row.name}: ${row.status}. ${row.message}${until}`;
  out.className = `outcome ${row.status === "failed" ? "failed" : fell ? "fell" : ""}`;
}

async function loadPreset(name: string): Promise<void> {
  document.body.dataset.preset = "";  // until the form shows this one (tests wait for its name)
  form.set(await api(`/api/presets/${encodeURIComponent(name)}`));
  document.body.dataset.preset = name;  // the form now shows it (tests wait for this)
  state.showingRun = false;
  await refreshProperties();
}

function download(name: string, text: string, type = "text/plain"): void {
  const a = document.createElement("a");
  a.href = URL.createObjectURL(new Blob([text], { type }));
  a.download = name;
  a.click();
  setTimeout(() => URL.revokeObjectURL(a.href), 1000);
}

// ------------------------------------------------------------------ runs -------------------
function runRequest(): Record<string, unknown> {
  const req: Record<string, any> = { name: ($("run-name") as HTMLInputElement).value, model: ($("model") as HTMLSelectElement).value, bicycle: form.value };
  const leaning = document.body.classList.contains("leaning");
  document.querySelectorAll<HTMLInputElement | HTMLSelectElement>("[data-run]").forEach((el) => {
    if (!leaning && el.closest(".rider-only")) return;
    const [group, key] = el.dataset.run!.split(".");
    req[group] ??= {};
    const value = group === "torques" || el instanceof HTMLSelectElement ? el.value : parseValue(el.value);
    // angles are entered in degrees (the labels say so); the API takes radians
    req[group][key] = "deg" in el.dataset && typeof value === "number" ? value * Math.PI / 180 : value;
  });
  req.controller = controllerSpec();
  return req;
}

function controllerSpec(): Record<string, unknown> {
  const spec: Record<string, unknown> = {};
  document.querySelectorAll<HTMLInputElement | HTMLSelectElement>("[data-ctrl]").forEach((el) => {
    const key = el.dataset.ctrl!;
    if (el instanceof HTMLSelectElement) spec[key] = el.value;
    else if (el.value.trim() !== "") spec[key] = parseValue(el.value);
  });
  document.querySelectorAll<HTMLInputElement>("[data-ctrl-list]").forEach((el) => {
    if (el.value.trim() !== "") spec[el.dataset.ctrlList!] = el.value.split(",").map(parseValue);
  });
  // a leaning rider's hip: its LQR choice and limit count only while the rider leans
  const leaning = document.body.classList.contains("leaning");
  const limits = [...document.querySelectorAll<HTMLInputElement>("[data-ctrl-limit]")]
    .filter((el) => leaning || !el.closest(".rider-only")).map((el) => el.value.trim());
  if (limits.some((v) => v !== "")) spec.limits = limits.map((v) => (v === "" ? 1e9 : parseValue(v)));
  const chosen = ($("ctrl-actuators") as HTMLSelectElement).value;
  if (leaning && chosen) spec.actuators = chosen.split(",");
  if (!leaning && spec.actuator === "rider_lean") spec.actuator = "steer";
  return spec;
}

function chosenModel(): ModelInfo | undefined {
  const kind = ($("model") as HTMLSelectElement).value;
  return models.find((m) => m.kind === kind);
}

/** The start's forward speed (m/s): the start field, or a wheel rate (rad/s) times the radius. */
function runSpeed(): number | string {
  const value = ($("start-value") as HTMLInputElement).value;
  if (chosenModel()?.start.units !== "rad/s") return parseValue(value);
  const R = Number(form.value?.geometry?.wheel_radius ?? 0.355);
  return Math.abs(Number(value) * R) || 1.0;
}

/** The model list and the start field as the registry gives them (`GET /api/models`). */
function showModels(list: ModelInfo[]): void {
  models = list;
  const sel = $("model") as HTMLSelectElement;
  for (const m of list) {
    const opt = new Option(m.title, m.kind);
    opt.title = m.description;
    sel.appendChild(opt);
  }
  sel.addEventListener("change", showStart);
  showStart();
}

/** The chosen model's start field (its name, units and default; a value typed is kept). */
function showStart(): void {
  const m = chosenModel();
  if (!m) return;
  const input = $("start-value") as HTMLInputElement;
  const was = input.dataset.run!.split(".")[1];
  startValues[was] = input.value;
  input.dataset.run = `initial.${m.start.name}`;
  input.value = startValues[m.start.name] ?? String(m.start.default);
  $("start-label").textContent = `${m.start.label} / (${m.start.units})`;
  document.body.dataset.model = m.kind;
}

function showRunErrors(e: unknown): void {
  const section = $("run-section");
  section.querySelectorAll(".field-error").forEach((el) => el.remove());
  section.querySelectorAll(".invalid").forEach((el) => el.classList.remove("invalid"));
  const box = $("run-error");
  box.textContent = "";
  if (!(e instanceof ApiError) || e.status !== 422) { box.textContent = String(e instanceof Error ? e.message : e); return; }
  const fields = e.fields();
  const rest = form.showErrors(fields.filter((f) => f.loc[0] === "bicycle")).map((m) => `bicycle: ${m}`);
  for (const f of fields) {
    if (f.loc[0] === "bicycle") continue;
    const el = f.loc[0] === "controller"
      ? document.querySelector(`[data-ctrl="${f.loc[1]}"], [data-ctrl-list="${f.loc[1]}"]`) ?? (f.loc[1] === "limits" ? document.querySelector("[data-ctrl-limit='0']") : null)
      : document.querySelector(`[data-run="${f.loc.slice(0, 2).join(".")}"]`);
    const msg = cleanMessage(f.msg);
    if (el) markInvalid(el, el.parentElement!, msg);
    else rest.push(`${f.loc.join(".")}: ${msg}`);
  }
  box.textContent = rest.join("\n");
}

async function startRun(): Promise<void> {
  const t0 = performance.now();
  showRunErrors(null);
  $("run-error").textContent = "";
  if (refuseInvalidBicycle()) return;
  let id: string, name: string | undefined;
  try {
    ({ id, name } = await api<{ id: string; name?: string }>("/api/runs", runRequest()));
  } catch (e) { showRunErrors(e); return; }
  state.running = id;
  ($("run") as HTMLButtonElement).disabled = true;
  ($("cancel") as HTMLButtonElement).disabled = false;
  $("run-status").textContent = "running 0 %";  // not the last run's outcome meanwhile
  // plotted once, as soon as the results are computed (the server saves them meanwhile), or
  // else when the run has ended
  let plotting: Promise<void> | null = null;
  const plot = (): Promise<void> => (plotting ??= (async () => {
    state.active = id;
    if (!state.runs.some((r) => r.id === id)) {  // named in the plots before the list is read
      state.runs = [{ id, name: name ?? id.slice(0, 6) } as RunRow, ...state.runs];
    }
    await showActive(t0);
  })());
  const early = fetchRunData(id, 4000, 2).then((d) => { state.data.set(id, d); return plot(); },
    () => undefined);  // not computed within 2 s (a long run), or no results: plotted at its end
  const progress = $("progress") as HTMLProgressElement;
  let row: RunRow;
  for (;;) {
    row = await api<RunRow>(`/api/runs/${id}?wait=0.25`);  // long poll: answers when done
    progress.value = row.progress;
    $("run-status").textContent = `${row.status} ${(100 * row.progress).toFixed(0)} %`;
    if (!["queued", "running"].includes(row.status)) break;
  }
  const tDone = performance.now();
  state.running = null;
  ($("run") as HTMLButtonElement).disabled = false;
  ($("cancel") as HTMLButtonElement).disabled = true;
  $("run-status").textContent = `${row.status}: ${row.message}`;
  showOutcome(row);
  if (row.status === "done" || row.status === "cancelled") {
    document.body.dataset.serverMs = (tDone - t0).toFixed(1);
    await early;
    await Promise.all([plot(), refreshRuns()]);
    document.body.dataset.sceneMs = (performance.now() - t0).toFixed(1);  // the 3D motion too
  } else {
    await early;
    $("run-error").textContent = row.message;
    await refreshRuns();
  }
  state.ended += 1;
  document.body.dataset.ended = String(state.ended);  // the run has ended and is listed
}

async function runData(id: string): Promise<RunData> {
  let d = state.data.get(id);
  // at most 4,000 samples a run for the plots (the downloads have every one)
  if (!d) { d = await fetchRunData(id, 4000); state.data.set(id, d); }
  return d;
}

/** Plot the active run (and any ticked for comparison), then give the 3D view its motion.
 * `clicked`: when Run was pressed, for the click-to-plot time (`body[data-run-ms]`). */
async function showActive(clicked?: number): Promise<void> {
  const ids = [...state.overlay];
  if (state.active && !ids.includes(state.active)) ids.unshift(state.active);
  const names = ids.map((id) => state.runs.find((r) => r.id === id)?.name ?? id.slice(0, 6));
  const unique = names.map((n, i) => (names.indexOf(n) !== i || names.lastIndexOf(n) !== i ? `${n} #${ids[i].slice(0, 4)}` : n));
  const runs: PlotRun[] = await Promise.all(ids.map(async (id, i) => ({ name: unique[i], data: await runData(id) })));
  const scene = state.active ? api<SceneJson>(`/api/runs/${state.active}/scene`) : null;
  const tPlot = performance.now();
  await plots.show(runs);
  await new Promise((drawn) => requestAnimationFrame(drawn));  // the charts are on screen
  document.body.dataset.plotMs = (performance.now() - tPlot).toFixed(1);
  if (clicked !== undefined) document.body.dataset.runMs = (performance.now() - clicked).toFixed(1);
  state.plotted += 1;
  document.body.dataset.plotted = String(state.plotted);
  if (scene) {
    const [s, v] = await Promise.all([scene, viewReady]);
    state.showingRun = true;
    v.setMotion(s);
    const scrub = $("scrub") as HTMLInputElement;
    scrub.max = String(Math.max(0, s.time.length - 1));
    scrub.value = "0";
    updateClock();
    document.body.dataset.scene = String(state.plotted);  // the 3D motion of that plot is in
  }
}

async function refreshRuns(): Promise<void> {
  state.runs = await api<RunRow[]>("/api/runs");
  const list = $("runs");
  list.replaceChildren(...state.runs.map((r) => {
    const li = document.createElement("li");
    li.dataset.id = r.id;
    if (r.id === state.active) li.classList.add("active");
    const box = document.createElement("input");
    box.type = "checkbox";
    box.checked = state.overlay.has(r.id);
    box.disabled = !["done", "cancelled"].includes(r.status);
    box.title = "overlay in the plots";
    box.addEventListener("change", () => { box.checked ? state.overlay.add(r.id) : state.overlay.delete(r.id); showActive(); });
    const name = document.createElement("span");
    name.className = "name";
    name.textContent = `${r.name} — ${r.model}, ${r.status}`;
    name.title = r.message;
    name.addEventListener("click", () => { if (box.disabled) return; state.active = r.id; refreshRuns(); showActive(); });
    li.append(box, name);
    if (["done", "cancelled"].includes(r.status)) {
      for (const fmt of ["nc", "csv", "png"]) {
        const a = document.createElement("a");
        a.href = `/api/runs/${r.id}/download/${fmt}`;
        a.textContent = fmt;
        a.dataset.download = fmt;
        li.appendChild(a);
      }
    }
    const del = document.createElement("button");
    del.textContent = "✕";
    del.title = "delete this run";
    del.addEventListener("click", async () => {
      await api(`/api/runs/${r.id}`, undefined, "DELETE").catch(() => undefined);
      state.overlay.delete(r.id);
      if (state.active === r.id) state.active = null;
      await refreshRuns();
    });
    li.appendChild(del);
    return li;
  }));
}

// ------------------------------------------------------------------ player -----------------
function updateClock(): void {
  if (!view) return;
  const t = view.time[view.frame] ?? 0;
  $("clock").textContent = `t = ${t.toFixed(3)} s`;
  ($("scrub") as HTMLInputElement).value = String(view.frame);
}

function play(): void {
  const v = view;  // in by now: there is a run to play
  if (!v?.time.length) return;
  state.playing = !state.playing;
  $("play").textContent = state.playing ? "❚❚ Pause" : "▶ Play";
  if (!state.playing) return;
  if (v.frame >= v.time.length - 1) v.show(0);
  let simTime = v.time[v.frame];
  let last = performance.now();
  const step = (now: number) => {
    if (!state.playing) return;
    const rate = Number(($("playback") as HTMLSelectElement).value);
    simTime += ((now - last) / 1000) * rate;
    last = now;
    const T = v.time;
    let lo = 0, hi = T.length - 1;
    while (lo < hi) { const mid = (lo + hi + 1) >> 1; if (T[mid] <= simTime) lo = mid; else hi = mid - 1; }
    v.show(lo);
    updateClock();
    if (lo >= T.length - 1) { state.playing = false; $("play").textContent = "▶ Play"; return; }
    requestAnimationFrame(step);
  };
  requestAnimationFrame(step);
}

// ------------------------------------------------------------------ start ------------------
async function main(): Promise<void> {
  const [presets, schema, modelList] = await starting;
  showModels(modelList);
  form = new SchemaForm($("form"), schema, propertiesSoon);
  const sel = $("preset") as HTMLSelectElement;
  // ROBI's bicycles, then the measured ones of BicycleParameters (Moore 2012) and Meijaard's
  // benchmark; one whose measured inertia is not a body's is shown, greyed, with the reason
  const groups: Record<string, string> = { bundled: "ROBI's bicycles", measured: "measured (BicycleParameters) and the benchmark" };
  for (const [group, label] of Object.entries(groups)) {
    const og = document.createElement("optgroup");
    og.label = label;
    for (const p of presets.filter((q) => (q.group ?? "bundled") === group)) {
      const opt = new Option(p.available === false ? `${p.name} (not a physical body)` : p.name, p.name);
      opt.disabled = p.available === false;
      opt.title = p.reason ?? p.description ?? "";
      og.appendChild(opt);
    }
    if (og.children.length) sel.appendChild(og);
  }
  sel.value = presets.some((p) => p.name === "robi-components") ? "robi-components" : presets[0].name;
  sel.addEventListener("change", () => loadPreset(sel.value));
  $("save-toml").addEventListener("click", async () => {
    try {
      const t = await api<{ toml: string; filename: string }>("/api/bicycle/toml", { bicycle: form.value });
      download(t.filename, t.toml, "application/toml");
    } catch (e) { $("bicycle-error").textContent = e instanceof ApiError ? "cannot save: fix the fields marked in red" : String(e); }
  });
  $("load-toml").addEventListener("change", async (ev) => {
    const file = (ev.target as HTMLInputElement).files?.[0];
    if (!file) return;
    try {
      form.set(await api("/api/bicycle/from-toml", { toml: await file.text() }));
      state.showingRun = false;
      await refreshProperties();
    } catch (e) {
      $("bicycle-error").textContent = e instanceof ApiError ? e.fields().map((f) => f.msg).join("\n") || e.message : String(e);
    }
  });
  $("run").addEventListener("click", startRun);
  const pidOnly = () => document.body.classList.toggle("pid", (document.querySelector("[data-ctrl='kind']") as HTMLSelectElement).value === "pid");
  document.querySelector("[data-ctrl='kind']")!.addEventListener("change", pidOnly);
  pidOnly();
  $("design").addEventListener("click", async () => {
    const out = $("design-out");
    const spec = controllerSpec();
    if (spec.kind === "none") spec.kind = "lqr";
    try {
      const speed = (spec.design_speed as number | undefined) ?? runSpeed();
      const d = await api<{ name: string; gains: number[][]; closed_loop: { real: number[]; imag: number[] }; open_loop: { real: number[] }; stable: boolean }>(
        "/api/control/design", { bicycle: form.value, model: ($("model") as HTMLSelectElement).value, controller: spec, speed });
      const fmt = (v: number) => v.toFixed(3).padStart(9);
      const axes = d.gains.length > 3
        ? "rows lean, steer, wheel, hip torque; columns lean, steer, rates, ∫lean, rider lean, its rate"
        : "rows lean, steer, wheel torque; columns lean, steer, rates, ∫lean";
      out.textContent = `${d.name}\nK (${axes}):\n` +
        d.gains.map((r) => r.map(fmt).join(" ")).join("\n") +
        `\nclosed-loop eigenvalues / (1/s): ${d.closed_loop.real.map((r, i) => `${r.toFixed(3)}${d.closed_loop.imag[i] ? (d.closed_loop.imag[i] > 0 ? "+" : "") + d.closed_loop.imag[i].toFixed(3) + "i" : ""}`).join(", ")}` +
        `\n${d.stable ? "stable" : "NOT stable"}; open-loop largest Re λ ${Math.max(...d.open_loop.real).toFixed(3)} 1/s`;
      out.dataset.stable = String(d.stable);
    } catch (e) { out.textContent = e instanceof ApiError ? e.fields().map((f) => `${f.loc.join(".")}: ${f.msg}`).join("\n") || e.message : String(e); }
  });
  $("cancel").addEventListener("click", () => { if (state.running) api(`/api/runs/${state.running}/cancel`, {}); });
  $("play").addEventListener("click", play);
  $("reset-view").addEventListener("click", () => view?.reset());
  $("follow-heading").addEventListener("change", (e) => { if (!view) return; view.followHeading = (e.target as HTMLInputElement).checked; view.show(view.frame); });
  $("scrub").addEventListener("input", () => { view?.show(Number(($("scrub") as HTMLInputElement).value)); updateClock(); });
  $("sweep").addEventListener("click", computeStability);
  $("sweep-vmax").addEventListener("input", stabilitySoon);
  // the view shows the chosen controller's closed loop (of the model chosen): follow them too
  document.querySelectorAll("#controller-box input, #controller-box select, #model").forEach((el) => {
    el.addEventListener("change", stabilitySoon);
  });
  await Promise.all([loadPreset(sel.value), refreshRuns()]);
  document.body.dataset.readyMs = String(Math.round(performance.now()));  // since navigation
  document.body.dataset.ready = "1";
  pageUsable();
}

main().catch((e) => { $("bicycle-error").textContent = `could not start: ${e}`; pageUsable(); });
