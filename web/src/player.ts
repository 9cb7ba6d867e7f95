// The 3D player: play, pause, scrub and the clock.
import { $, page, state } from "./page";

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
