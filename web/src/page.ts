// What the page's panels share: element lookup, the page's state, the form, the plots and the
// 3D view.
import type { ModelInfo, RunData, RunRow } from "./api";
import type { SchemaForm } from "./form";
import { Plots } from "./plots";
import type { View3D } from "./view3d";

export const $ = <T extends HTMLElement>(id: string) => document.getElementById(id) as T;

export const state = {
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

/** The parts made at start: the bicycle form, the registered models (robi.models, as the
 * server lists them), the 3D view once made and the bicycle at rest meanwhile. */
export const page = {
  form: undefined as unknown as SchemaForm,
  models: [] as ModelInfo[],
  view: null as View3D | null,
  restParts: null as Parameters<View3D["setParts"]> | null,
};

export const plots = new Plots($("plots"));

// the 3D view draws in a worker (three.js, most of the page's script, is loaded there, and its
// WebGL context and shaders, 0.4-0.5 s in software GL, are made there); it is made once the
// page is usable, so that the worker's start does not compete with the form's
let pageUsable: () => void = () => undefined;
const usable = new Promise<void>((resolve) => { pageUsable = resolve; });
/** Say the page is usable: the 3D view is made now. */
export function markUsable(): void { pageUsable(); }
const viewModule = import("./view3d");
export const viewReady: Promise<View3D> = usable.then(() => viewModule).then((m) => {
  page.view = new m.View3D($("view3d"));
  if (page.restParts) page.view.setParts(...page.restParts);
  return page.view;
});

export function debounce(fn: () => void, ms: number): () => void {
  let t: number | undefined;
  return () => { clearTimeout(t); t = window.setTimeout(fn, ms); };
}

export function download(name: string, text: string, type = "text/plain"): void {
  const a = document.createElement("a");
  a.href = URL.createObjectURL(new Blob([text], { type }));
  a.download = name;
  a.click();
  setTimeout(() => URL.revokeObjectURL(a.href), 1000);
}
