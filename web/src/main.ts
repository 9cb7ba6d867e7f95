// ROBI's page: edit a bicycle, run it, see the plots and the bicycle move. Each panel is a
// module (bicycle, models, controller, stability, turns, courses, optimal, runs, player); page
// holds what they share.
import "./style.css";
import { api, checkHealth, type ModelInfo } from "./api";
import { propertiesSoon, setupBicycle, type Preset } from "./bicycle";
import { setupController } from "./controller";
import { SchemaForm } from "./form";
import { showModels } from "./models";
import { $, markUsable, page, plots, state } from "./page";
import { play, updateClock } from "./player";
import { refreshRuns, startRun } from "./runs";
import { computeStability, stabilitySoon } from "./stability";
import { setupCourses } from "./courses";
import { setupOptimal } from "./optimal";
import { setupTurns } from "./turns";
import { keep, setupWorkspace, startWith } from "./workspace";

// the page's first questions go out before anything else is built (the answers come meanwhile)
void checkHealth();  // a server compiling its code (a fresh install) says so at once
const starting = Promise.all([api<Preset[]>("/api/presets"), api<Record<string, unknown>>("/api/schema/bicycle"), api<ModelInfo[]>("/api/models")]);
(window as unknown as { robi: unknown }).robi = { state, get view() { return page.view; }, checkHealth };

async function main(): Promise<void> {
  const [presets, schema, modelList] = await starting;
  showModels(modelList);
  page.form = new SchemaForm($("form"), schema, propertiesSoon);
  const sel = setupBicycle(presets);
  $("run").addEventListener("click", startRun);
  // Enter in a run field runs it, as the Run button does (not while one is running)
  $("run-section").addEventListener("keydown", (e) => {
    if (e.key === "Enter" && e.target instanceof HTMLInputElement && e.target.type !== "checkbox" && !($("run") as HTMLButtonElement).disabled) startRun();
  });
  setupController();
  setupTurns();
  setupOptimal();
  // the course list fills in when it comes: the page does not wait for it to be usable
  setupCourses().catch((e) => { $("course-out").textContent = `courses: ${e}`; });
  $("cancel").addEventListener("click", () => { if (state.running) api(`/api/runs/${state.running}/cancel`, {}); });
  $("play").addEventListener("click", play);
  const angles = $("angle-unit") as HTMLSelectElement;
  angles.value = plots.degrees ? "deg" : "rad";
  angles.addEventListener("change", () => plots.setDegrees(angles.value === "deg"));
  $("reset-view").addEventListener("click", () => page.view?.reset());
  $("follow-heading").addEventListener("change", (e) => { if (!page.view) return; page.view.followHeading = (e.target as HTMLInputElement).checked; page.view.show(page.view.frame); });
  $("scrub").addEventListener("input", () => { page.view?.show(Number(($("scrub") as HTMLInputElement).value)); updateClock(); });
  $("sweep").addEventListener("click", computeStability);
  $("sweep-vmax").addEventListener("input", stabilitySoon);
  // the view shows the chosen controller's closed loop (of the model chosen): follow them too
  document.querySelectorAll("#controller-box input, #controller-box select, #model").forEach((el) => {
    el.addEventListener("change", stabilitySoon);
  });
  setupWorkspace();
  await Promise.all([startWith(sel.value), refreshRuns()]);
  keep();  // from now on the page's work is kept in the browser as it changes
  document.body.dataset.readyMs = String(Math.round(performance.now()));  // since navigation
  document.body.dataset.ready = "1";
  markUsable();
}

main().catch((e) => { $("bicycle-error").textContent = `could not start: ${e}`; markUsable(); });
