// The eigenvalue view and the side and top drawings of the bicycle being edited.
import { api, ApiError, type StabilityJson } from "./api";
import { parseValue } from "./form";
import { controllerSpec } from "./controller";
import { $, debounce, page } from "./page";
import { plotStability } from "./plots";

let stabilityRound = 0;

/** Eigenvalues against speed of the bicycle being edited (the latest answer wins). */
export async function computeStability(): Promise<void> {
  const round = ++stabilityRound;
  $("sweep-status").textContent = "computing…";
  try {
    const s = await api<StabilityJson>("/api/stability", { bicycle: page.form.value, speed_max: parseValue(($("sweep-vmax") as HTMLInputElement).value), points: 300, controller: controllerSpec(), model: ($("model") as HTMLSelectElement).value });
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
export function stabilitySoon(): void {
  document.body.dataset.stabilityPending = "1";
  stabilityLater();
}

let drawingRound = 0;

/** The side and top views of the bicycle being edited (SVG drawn by the library). */
async function redraw(): Promise<void> {
  const round = ++drawingRound;
  try {
    const svg = await api<string>("/api/bicycle/drawing", { bicycle: page.form.value });
    if (round !== drawingRound) return;
    ($("drawing") as HTMLImageElement).src = `data:image/svg+xml;charset=utf-8,${encodeURIComponent(svg)}`;
    document.body.dataset.drawn = String(Number(document.body.dataset.drawn ?? 0) + 1);
  } catch { /* the bicycle's own errors are shown beside its fields */ }
}
export const redrawSoon = debounce(redraw, 600);

