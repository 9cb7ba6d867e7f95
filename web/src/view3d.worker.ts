// The 3D view's drawing, in a worker (see scene3d.ts): the page sends its OffscreenCanvas first,
// then what changes; the worker says when it has drawn a frame, or that it cannot draw.
import { Scene3D, type SceneMessage } from "./scene3d";

let scene: Scene3D | null = null;
let handled = 0;  // the page's messages handled: a frame drawn shows all of them

self.onmessage = (e: MessageEvent<{ kind: "canvas"; canvas: OffscreenCanvas; size: SceneMessage } | SceneMessage>) => {
  const m = e.data;
  try {
    if (m.kind === "canvas") {
      scene = new Scene3D(m.canvas, () => self.postMessage({ kind: "drawn", handled }));
      scene.handle(m.size);
      scene.start();  // here at once: the context is made off the page's thread
    } else {
      handled += 1;
      scene?.handle(m);
    }
  } catch (err) {
    self.postMessage({ kind: "failed", message: String(err) });
  }
};
