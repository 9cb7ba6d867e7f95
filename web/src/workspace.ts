// The page's work kept: the bicycle, the model, the run and controller fields, in the browser's
// storage (a reload finds them again), in a workspace file (Save/Load), and a stored run's
// request put back into the form when the run is opened.
import { loadPreset, refreshProperties, showSource } from "./bicycle";
import { $, download, page } from "./page";

const KEY = "robi.workspace";
const VERSION = 1;

/** A workspace: the bicycle description (as the API takes it), where it came from, and every
 * run-panel field as typed (strings; angles in degrees, as shown). */
export interface Workspace { robi_workspace: number; bicycle: Record<string, unknown>; source: string; fields: Record<string, string | boolean> }

type Field = HTMLInputElement | HTMLSelectElement;

/** The run panel's fields, each by a stable key (its data-run / data-ctrl… attribute or id). */
function fields(): [string, Field][] {
  const out: [string, Field][] = [];
  document.querySelectorAll<Field>("#run-section input, #run-section select").forEach((el) => {
    const d = el.dataset;
    // the start field's data-run follows the model: keyed by its id, as the model is restored first
    const key = el.id === "start-value" ? "id:start-value" : d.run ? `run:${d.run}` : d.ctrl ? `ctrl:${d.ctrl}`
      : d.ctrlList ? `list:${d.ctrlList}` : d.ctrlLimit ? `limit:${d.ctrlLimit}` : el.id ? `id:${el.id}` : "";
    if (key) out.push([key, el]);
  });
  return out;
}

function sourceLabel(): string {
  const sel = $("preset") as HTMLSelectElement;
  const opt = sel.selectedOptions[0];
  return opt?.dataset.source ? opt.textContent ?? "" : `preset:${sel.value}`;
}

/** The page's work now. */
export function snapshot(): Workspace {
  const values: Record<string, string | boolean> = {};
  for (const [key, el] of fields()) values[key] = el instanceof HTMLInputElement && el.type === "checkbox" ? el.checked : el.value;
  return { robi_workspace: VERSION, bicycle: page.form.value, source: sourceLabel(), fields: values };
}

function setField(el: Field, value: string | boolean): void {
  if (el instanceof HTMLInputElement && el.type === "checkbox") el.checked = Boolean(value);
  else el.value = String(value);
  el.dispatchEvent(new Event("change", { bubbles: true }));  // what follows a field (the model's start, PID fields)
}

/** Put a workspace into the page: the model first (it names the start field), then the rest. */
export async function restore(ws: Workspace): Promise<void> {
  if (!ws || ws.robi_workspace !== VERSION || typeof ws.bicycle !== "object" || typeof ws.fields !== "object")
    throw new Error("not a ROBI workspace file (robi_workspace: 1, bicycle, fields)");
  const model = ws.fields["id:model"];
  if (typeof model === "string") setField($("model") as HTMLSelectElement, model);
  const byKey = new Map(fields());
  for (const [key, value] of Object.entries(ws.fields)) {
    const el = byKey.get(key);
    if (el && key !== "id:model") setField(el, value);
  }
  const preset = ws.source.startsWith("preset:") ? ws.source.slice(7) : null;
  if (preset && [...($("preset") as HTMLSelectElement).options].some((o) => o.value === preset && !o.disabled)) {
    ($("preset") as HTMLSelectElement).value = preset;
    ($("preset") as HTMLSelectElement).querySelector("option[data-source]")?.remove();
  } else showSource(ws.source || "workspace");
  page.form.set(ws.bicycle);
  await refreshProperties();
  document.body.dataset.preset = preset ?? ws.source;  // the form shows it (tests wait for this)
}

/** Keep the page's work in the browser's storage as it changes (a reload restores it). */
let keeping = false;
export function keep(): void {
  if (keeping) return;
  keeping = true;
  const save = () => {
    try { localStorage.setItem(KEY, JSON.stringify(snapshot())); } catch { /* full or off: not kept */ }
  };
  let t: number | undefined;
  const soon = () => { clearTimeout(t); t = window.setTimeout(save, 300); };
  document.addEventListener("input", soon);
  document.addEventListener("change", soon);
  window.addEventListener("pagehide", save);
}

/** The work kept from the last visit, if any (null when none, or unreadable). */
export function kept(): Workspace | null {
  try {
    const text = localStorage.getItem(KEY);
    return text ? JSON.parse(text) as Workspace : null;
  } catch { return null; }
}

/** Open a stored run's request in the form: its model, bicycle, start, torques, solver and
 * controller, as when it was run (angles back in degrees). */
export async function openRequest(req: Record<string, any>, name: string): Promise<void> {
  const ws: Workspace = { robi_workspace: VERSION, bicycle: req.bicycle, source: `run: ${name}`, fields: {} };
  ws.fields["id:model"] = String(req.model ?? "robi");
  ws.fields["id:run-name"] = "";
  const model = page.models.find((m) => m.kind === req.model);
  for (const [key, el] of fields()) {
    const d = el.dataset;
    let value: unknown;
    if (key === "id:start-value" && model) value = req.initial?.[model.start.name];
    else if (d.run) { const [g, k] = d.run.split("."); value = req[g]?.[k]; }
    else if (d.ctrl) value = req.controller?.[d.ctrl];
    else if (d.ctrlList) value = req.controller?.[d.ctrlList]?.join(",");
    else if (d.ctrlLimit) { const lim = req.controller?.limits?.[Number(d.ctrlLimit)]; value = lim === undefined || lim >= 1e9 ? "" : lim; }
    else if (el.id === "ctrl-actuators") value = (req.controller?.actuators ?? []).join(",");
    if (value === undefined || value === null) {
      // a controller field the run left out is blank (its kind: none); a run field keeps its value
      if (d.ctrl === "kind") ws.fields[key] = "none";
      else if (d.ctrl || d.ctrlList || d.ctrlLimit) ws.fields[key] = el instanceof HTMLSelectElement ? el.value : "";
      continue;
    }
    ws.fields[key] = "deg" in d && typeof value === "number" ? String(Number((value * 180 / Math.PI).toPrecision(12))) : String(value);
  }
  await restore(ws);
}

/** Start the page with the last visit's work, else the preset chosen. */
export async function startWith(preset: string): Promise<void> {
  const ws = kept();
  if (ws) {
    try { await restore(ws); return; } catch { /* an older page's: start afresh */ }
  }
  await loadPreset(preset);
}

/** The Save/Load workspace buttons: the bicycle, the model, the run and controller fields in
 * one JSON file. */
export function setupWorkspace(): void {
  $("save-workspace").addEventListener("click", () => {
    download("robi-workspace.json", JSON.stringify(snapshot(), null, 1), "application/json");
  });
  $("load-workspace").addEventListener("change", async (ev) => {
    const input = ev.target as HTMLInputElement;
    const file = input.files?.[0];
    if (!file) return;
    const err = $("bicycle-error");
    try {
      if (file.size > 2_000_000) throw new Error(`${file.name} is ${file.size} bytes; allowed: at most 2 MB`);
      await restore(JSON.parse(await file.text()) as Workspace);
      err.textContent = "";
    } catch (e) {
      err.textContent = `Load workspace: ${e instanceof Error ? e.message : e}`;
    }
    input.value = "";  // the same file again is a change
  });
}
