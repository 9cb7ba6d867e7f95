// The model list and the start field, as the registry gives them (`GET /api/models`).
import type { ModelInfo } from "./api";
import { parseValue } from "./form";
import { $, page } from "./page";

const startValues: Record<string, string> = {};  // what was typed in each start field (by name)

export function chosenModel(): ModelInfo | undefined {
  const kind = ($("model") as HTMLSelectElement).value;
  return page.models.find((m) => m.kind === kind);
}

/** The start's forward speed (m/s): the start field, or a wheel rate (rad/s) times the radius. */
export function runSpeed(): number | string {
  const value = ($("start-value") as HTMLInputElement).value;
  if (chosenModel()?.start.units !== "rad/s") return parseValue(value);
  const R = Number(page.form.value?.geometry?.wheel_radius ?? 0.355);
  return Math.abs(Number(value) * R) || 1.0;
}

/** The model list and the start field as the registry gives them (`GET /api/models`). */
export function showModels(list: ModelInfo[]): void {
  page.models = list;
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
  // the steer limit: a field of the models that have one (its default theirs), else none
  const limit = $("steer-limit-field");
  limit.hidden = m.steer_limit == null;
  const field = limit.querySelector("input")!;
  if (m.steer_limit != null && !field.dataset.typed) field.value = String(Number((m.steer_limit * 180 / Math.PI).toPrecision(6)));
  field.oninput = () => { field.dataset.typed = "1"; };
}
