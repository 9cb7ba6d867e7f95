// The run panel and the run list: a run's request, its progress, plots, 3D motion and files.
import { api, ApiError, compilingWords, server, runData as fetchRunData, type RunData, type RunRow, type SceneJson } from "./api";
import { refuseInvalidBicycle } from "./bicycle";
import { controllerSpec } from "./controller";
import { cleanMessage, linkFields, markInvalid, parseValue } from "./form";
import { $, page, plots, state, viewReady } from "./page";
import { updateClock } from "./player";
import { openRequest } from "./workspace";
import { RUN_COLOURS, type PlotRun } from "./plots";

/** Each run's colour while it is plotted beside others: given when it first shows and kept
 * (it followed the run's place in the overlay and changed when another was unticked). */
const colours = new Map<string, string>();
function colourOf(id: string, shown: string[]): string {
  let c = colours.get(id);
  if (!c) {
    const taken = new Set(shown.map((s) => colours.get(s)).filter(Boolean));
    c = RUN_COLOURS.find((k) => !taken.has(k)) ?? RUN_COLOURS[colours.size % RUN_COLOURS.length];
    colours.set(id, c);
  }
  return c;
}

function runRequest(): Record<string, unknown> {
  const req: Record<string, any> = { name: ($("run-name") as HTMLInputElement).value, model: ($("model") as HTMLSelectElement).value, bicycle: page.form.value };
  const leaning = document.body.classList.contains("leaning");
  document.querySelectorAll<HTMLInputElement | HTMLSelectElement>("[data-run]").forEach((el) => {
    if (!leaning && el.closest(".rider-only")) return;
    if (el.closest("[hidden]")) return;  // a field of another model (the steer limit)
    const [group, key] = el.dataset.run!.split(".");
    req[group] ??= {};
    const value = group === "torques" || el instanceof HTMLSelectElement ? el.value : parseValue(el.value);
    // angles are entered in degrees (the labels say so); the API takes radians
    req[group][key] = "deg" in el.dataset && typeof value === "number" ? value * Math.PI / 180 : value;
  });
  req.controller = controllerSpec();
  return req;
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

function showRunErrors(e: unknown): void {
  const section = $("run-section");
  section.querySelectorAll(".field-error").forEach((el) => el.remove());
  section.querySelectorAll(".invalid").forEach((el) => el.classList.remove("invalid"));
  const box = $("run-error");
  box.textContent = "";
  if (!(e instanceof ApiError) || e.status !== 422) { box.textContent = String(e instanceof Error ? e.message : e); return; }
  const fields = e.fields();
  const rest = page.form.showErrors(fields.filter((f) => f.loc[0] === "bicycle")).map((m) => `bicycle: ${m}`);
  const refused: Element[] = [...document.querySelectorAll("#form .invalid")];
  for (const f of fields) {
    if (f.loc[0] === "bicycle") continue;
    const el = f.loc[0] === "controller"
      ? document.querySelector(`[data-ctrl="${f.loc[1]}"], [data-ctrl-list="${f.loc[1]}"]`) ?? (f.loc[1] === "limits" ? document.querySelector("[data-ctrl-limit='0']") : null)
      : document.querySelector(`[data-run="${f.loc.slice(0, 2).join(".")}"]`);
    const msg = cleanMessage(f.msg);
    if (el) {
      markInvalid(el, el.parentElement!, msg);
      if (!refused.includes(el)) refused.push(el);
    } else rest.push(`${f.loc.join(".")}: ${msg}`);
  }
  // beside Run, whatever is scrolled away: each refused field by its label, a link to it
  if (refused.length) linkFields(box, `Not run: ${refused.length === 1 ? "this field was" : `${refused.length} fields were`} refused (each said beside it): `, refused, rest);
  else box.textContent = rest.join("\n");
}

export async function startRun(): Promise<void> {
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
    $("run-status").textContent = row.progress === 0 && server.compiling && row.status === "running"
      ? `waiting: the server is ${compilingWords(server.compiling)}`
      : `${row.status} ${(100 * row.progress).toFixed(0)} %`;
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
  const ids = plottedIds();
  const names = ids.map((id) => state.runs.find((r) => r.id === id)?.name ?? id.slice(0, 6));
  const unique = names.map((n, i) => (names.indexOf(n) !== i || names.lastIndexOf(n) !== i ? `${n} #${ids[i].slice(0, 4)}` : n));
  for (const id of [...colours.keys()]) if (!ids.includes(id)) colours.delete(id);  // free again
  ids.forEach((id) => colourOf(id, ids));
  markColours(ids.length > 1);
  const runs: PlotRun[] = await Promise.all(ids.map(async (id, i) => ({ name: unique[i], data: await runData(id), colour: colours.get(id) })));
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

/** Open a stored run: its outcome said, its bicycle and settings back in the form (as when it
 * was run), its plots and 3D motion shown. */
async function openRun(r: RunRow): Promise<void> {
  const row = await api<RunRow>(`/api/runs/${r.id}`);
  if (row.request) {
    state.showingRun = false;  // the form's bicycle at rest until the run's motion comes
    await openRequest(row.request as Record<string, any>, row.name);
  }
  showOutcome(row);
  if (!["done", "cancelled"].includes(row.status)) return;
  state.active = r.id;
  await refreshRuns();
  await showActive();
  document.body.dataset.opened = r.id;  // the run is in the form and the plots (tests wait for this)
}

/** The runs plotted: the active one first, then those ticked for comparison. */
function plottedIds(): string[] {
  const ids = [...state.overlay];
  if (state.active && !ids.includes(state.active)) ids.unshift(state.active);
  return ids;
}

/** Mark each listed run with its colour in the plots while runs are overlaid. */
function markColours(overlaid: boolean): void {
  document.querySelectorAll<HTMLElement>("#runs li").forEach((li) => {
    const c = overlaid ? colours.get(li.dataset.id!) : undefined;
    const name = li.querySelector<HTMLElement>(".name")!;
    name.style.borderLeft = c ? `4px solid ${c}` : "";
    li.dataset.colour = c ?? "";
  });
}

export async function refreshRuns(): Promise<void> {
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
    name.title = `${r.name}\n${r.model}, ${r.status}${r.message ? `: ${r.message}` : ""}`;  // whole, on hover
    name.addEventListener("click", () => openRun(r));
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
    del.title = "delete this run (click twice: it asks first)";
    del.addEventListener("click", async () => {
      // the first click asks (the button says "delete?" for 4 s); the second deletes
      if (!del.classList.contains("armed")) {
        del.classList.add("armed");
        del.textContent = "delete?";
        window.setTimeout(() => { del.classList.remove("armed"); del.textContent = "✕"; }, 4000);
        return;
      }
      const plotted = state.active === r.id || state.overlay.has(r.id);
      const active = state.active === r.id;
      await api(`/api/runs/${r.id}`, undefined, "DELETE").catch(() => undefined);
      state.overlay.delete(r.id);
      state.data.delete(r.id);
      if (active) state.active = null;
      await refreshRuns();
      if (plotted) await showActive();  // a deleted run is drawn no more
      if (active) {  // nor moves in the 3D view, nor is the outcome said of it
        state.showingRun = false;
        if (page.restParts && page.view) page.view.rest(...page.restParts);
        ($("scrub") as HTMLInputElement).max = "0";
        updateClock();
        $("outcome").textContent = `${r.name}: deleted.`;
        $("outcome").className = "outcome";
      }
      document.body.dataset.deleted = String(Number(document.body.dataset.deleted ?? 0) + 1);
    });
    li.appendChild(del);
    return li;
  }));
  markColours(plottedIds().length > 1);  // the active run ticked too is one run, not two
}

