// The 3D player: play, pause, scrub and the clock.
import type { SceneJson } from "./api";
import { $, page, state, viewReady } from "./page";
import type { CourseGround } from "./scene3d";

export function updateClock(): void {
  if (!page.view) return;
  const t = page.view.time[page.view.frame] ?? 0;
  $("clock").textContent = `t = ${t.toFixed(3)} s`;
  ($("scrub") as HTMLInputElement).value = String(page.view.frame);
  document.dispatchEvent(new CustomEvent("robi:frame"));  // a course's top view marks it
}

export function play(): void {
  const v = page.view;  // in by now: there is a run to play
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

/** Show a panel's ride (a course's, an optimum's) in the 3D view, stopped at its start, the
 * course on the ground under it; the panel's button ``button`` then plays it. */
export async function showRide(scene: SceneJson, ground: CourseGround, button: string): Promise<void> {
  const v = await viewReady;
  state.playing = false;
  $("play").textContent = "▶ Play";
  state.showingRun = true;
  v.setMotion(scene, ground);
  const scrub = $("scrub") as HTMLInputElement;
  scrub.max = String(Math.max(0, scene.time.length - 1));
  scrub.value = "0";
  updateClock();
  ($(button) as HTMLButtonElement).disabled = false;
}

/** A panel's "▶ Play in the 3D view": the view scrolled to, the ride played. */
export function playInView(): void {
  $("view-section").scrollIntoView({ behavior: "smooth", block: "start" });
  if (!state.playing) play();
}
