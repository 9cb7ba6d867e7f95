// The bicycle panel: presets, the form's live properties (links, 3D at rest), the TOML file.
import { api, ApiError, type Properties } from "./api";
import { linkFields } from "./form";
import { $, debounce, download, page, state } from "./page";
import { redrawSoon, stabilitySoon } from "./stability";

export interface Preset { name: string; description?: string; group?: string; available?: boolean; reason?: string }

export async function refreshProperties(): Promise<void> {
  markLeaning();
  const err = $("bicycle-error");
  try {
    const p = await api<Properties>("/api/bicycle/properties", { bicycle: page.form.value });
    page.form.showErrors([]);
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
    // derived, read-only: what a rider reads off a geometry table
    $("geometry-readout").textContent = `trail c = ${p.trail.toFixed(4)} m, head angle ${(p.head_angle * 180 / Math.PI).toFixed(2)}° (derived from R, α and e)` +
      (p.links_only ? ". Given by its links: each link's mass, COM and inertia stay in the link's own frame, so a geometry edit moves them with it (the COMs above change)." : ".");
    if (!state.showingRun) {
      page.restParts = [p.scene, p.ties ?? []];
      page.view?.setParts(...page.restParts);
      if (page.view?.onCourse) page.view.setCourse(null);  // the bicycle at rest: no course
    }
    document.body.dataset.bicycleOk = "1";
    markStale(false);
    stabilitySoon();
    redrawSoon();
  } catch (e) {
    // a lost server is said on the banner: the bicycle is not invalid for it
    if (e instanceof ApiError && e.status === 0) return;
    document.body.dataset.bicycleOk = "0";
    markStale(true);
    if (e instanceof ApiError && e.status === 422) {
      const left = page.form.showErrors(e.fields());
      err.textContent = left.join("\n");
    } else {
      err.textContent = String(e);
    }
  }
}

/** A rider with a hip hinge leans: show its start and torque in the run panel. */
function markLeaning(): void {
  document.body.classList.toggle("leaning", Boolean(page.form?.value?.rider?.hinge));
}

/** Every change of the bicycle: the leaning rider's fields at once, its properties soon. */
export function propertiesSoon(): void {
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
export function refuseInvalidBicycle(): boolean {
  if (document.body.dataset.bicycleOk !== "0") return false;
  const box = $("run-error");
  const bad = [...document.querySelectorAll<HTMLElement>("#form .invalid")];
  linkFields(box, "Not run: the bicycle has invalid fields: ", bad);
  if (!bad.length) box.append(document.createTextNode($("bicycle-error").textContent || "see the bicycle panel."));
  return true;
}

/** Say where the form's bicycle came from in the preset box: a file or a stored run's, which
 * no preset is (the box kept the last preset's name). */
export function showSource(label: string): void {
  const sel = $("preset") as HTMLSelectElement;
  let opt = sel.querySelector<HTMLOptionElement>("option[data-source]");
  if (!opt) {
    opt = new Option("", "");
    opt.dataset.source = "1";
    sel.prepend(opt);
  }
  opt.textContent = label;
  opt.value = `\u0000${label}`;  // no preset has this name
  sel.value = opt.value;
}

export async function loadPreset(name: string): Promise<void> {
  ($("preset") as HTMLSelectElement).querySelector("option[data-source]")?.remove();
  document.body.dataset.preset = "";  // until the form shows this one (tests wait for its name)
  page.form.set(await api(`/api/presets/${encodeURIComponent(name)}`));
  document.body.dataset.preset = name;  // the form now shows it (tests wait for this)
  state.showingRun = false;
  await refreshProperties();
}

const refreshSoon = debounce(refreshProperties, 120);

/** The preset list (ROBI's bicycles, then the measured ones) and the TOML buttons. */
export function setupBicycle(presets: Preset[]): HTMLSelectElement {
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
      const t = await api<{ toml: string; filename: string }>("/api/bicycle/toml", { bicycle: page.form.value });
      download(t.filename, t.toml, "application/toml");
    } catch (e) { $("bicycle-error").textContent = e instanceof ApiError ? "cannot save: fix the fields marked in red" : String(e); }
  });
  $("load-toml").addEventListener("change", async (ev) => {
    const file = (ev.target as HTMLInputElement).files?.[0];
    if (!file) return;
    try {
      const bike = await api<{ name?: string }>("/api/bicycle/from-toml", { toml: await file.text() });
      page.form.set(bike);
      showSource(`file: ${file.name}`);
      state.showingRun = false;
      await refreshProperties();
    } catch (e) {
      $("bicycle-error").textContent = e instanceof ApiError ? e.fields().map((f) => f.msg).join("\n") || e.message : String(e);
    }
  });
  return sel;
}
