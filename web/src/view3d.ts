// The 3D view on the page: its canvas, the camera (orbit, pan, zoom, follow) and the run's
// frames. The drawing (three.js, scene3d.ts) runs in a worker on an OffscreenCanvas, so that the
// WebGL context, the shaders and each frame never hold the page's thread; where a worker cannot
// draw, it runs here. No three.js is loaded on the page's thread unless then.
import type { SceneJson, ScenePart, SceneTie } from "./api";
import type { CourseGround, Scene3D, SceneMessage } from "./scene3d";

export class View3D {
  private el = document.createElement("canvas");
  private send: ((m: SceneMessage, transfer: Transferable[]) => void) | null = null;
  private queue: [SceneMessage, Transferable[]][] = [];  // until the drawing is ready
  private sent = 0;
  private motions: number[][][] = [];
  private parts: [ScenePart[], SceneTie[]] | null = null;
  private course: CourseGround | null = null;
  private target = [0.5, 0, 0.5];  // the rear frame's place (followed)
  private pan = [0, 0];  // the user's offset from it, in the ground plane
  private heading = 0;  // the rear frame's heading (rad), for a camera that turns with it
  private yaw = -1.3;
  private tilt = 0.35;
  private dist = 4.0;
  followHeading = false;
  time: number[] = [];
  frame = 0;

  constructor(private root: HTMLElement) {
    root.appendChild(this.el);
    this.startDrawing();
    new ResizeObserver(() => this.resize()).observe(root);
    this.resize();
    this.drag();
    this.place();
  }

  /** The drawing in a worker where the browser can (else here, once three.js has loaded). */
  private startDrawing(): void {
    const local = () => {
      this.send = null;  // queued meanwhile
      this.queue = [];
      this.sent = 0;
      const canvas = "transferred" in this.el.dataset ? this.fresh() : this.el;
      this.root.dataset.drawing = "page";
      this.replay();  // what the worker was told, again
      import("./scene3d").then(({ Scene3D }) => {
        let handled = 0;
        const scene: Scene3D = new Scene3D(canvas, () => this.drawn(handled));
        this.ready((m) => { handled += 1; scene.handle(m); });
      });
    };
    if (typeof this.el.transferControlToOffscreen !== "function" || typeof Worker !== "function") {
      local();
      return;
    }
    const worker = new Worker(new URL("./view3d.worker.ts", import.meta.url), { type: "module" });
    const offscreen = this.el.transferControlToOffscreen();
    this.el.dataset.transferred = "";
    worker.onmessage = (e: MessageEvent<{ kind: string; handled?: number }>) => {
      if (e.data.kind === "drawn") this.drawn(e.data.handled ?? 0);
      else if (e.data.kind === "failed") {  // no WebGL in a worker here: draw on the page
        worker.terminate();
        local();
      }
    };
    worker.postMessage({ kind: "canvas", canvas: offscreen, size: this.sizeMessage() }, [offscreen]);
    this.root.dataset.drawing = "worker";
    this.ready((m, transfer) => worker.postMessage(m, transfer));
  }

  /** Tell the drawing all it shows: the bicycle, the run's motions, the frame and camera. */
  private replay(): void {
    this.post(this.sizeMessage());
    if (this.parts) this.setParts(...this.parts);
    if (this.motions.length) this.postMotions();
    if (this.course) this.post({ kind: "course", course: this.course });
    this.show(this.frame);
  }

  /** A new canvas in the old one's place (one handed to a worker cannot draw here). */
  private fresh(): HTMLCanvasElement {
    const canvas = document.createElement("canvas");
    canvas.style.cssText = this.el.style.cssText;
    this.el.replaceWith(canvas);
    this.el = canvas;
    this.drag();
    return canvas;
  }

  private ready(send: (m: SceneMessage, transfer: Transferable[]) => void): void {
    this.send = send;
    for (const [m, transfer] of this.queue.splice(0)) send(m, transfer);
  }

  private post(m: SceneMessage, transfer: Transferable[] = []): void {
    this.sent += 1;
    this.root.dataset.sent = String(this.sent);
    if (this.send) this.send(m, transfer);
    else this.queue.push([m, transfer]);
  }

  /** A frame is drawn, showing the first ``handled`` messages: the page says how many frames,
   * and whether all it has sent is on screen (``data-sent`` = ``data-shown``; tests wait so). */
  private drawn(handled: number): void {
    this.root.dataset.drawn = String(Number(this.root.dataset.drawn ?? 0) + 1);
    this.root.dataset.shown = String(handled);
  }

  private sizeMessage(): SceneMessage {
    const w = this.root.clientWidth || 600, h = this.root.clientHeight || 340;
    return { kind: "size", width: w, height: h, ratio: window.devicePixelRatio };
  }

  private resize(): void {
    const m = this.sizeMessage() as { width: number; height: number };
    Object.assign(this.el.style, { width: `${m.width}px`, height: `${m.height}px` });
    this.post(this.sizeMessage());
  }

  /** Place the camera: orbit about the followed point, above the ground; the ground goes with
   * the bicycle (in whole cells, so it does not seem to slide). */
  private place(): void {
    const t = [this.target[0] + this.pan[0], this.target[1] + this.pan[1], this.target[2]];
    const a = this.yaw + (this.followHeading ? this.heading : 0);
    const c = Math.cos(this.tilt) * this.dist;
    const position = [t[0] + c * Math.cos(a), t[1] + c * Math.sin(a), t[2] + this.dist * Math.sin(this.tilt)];
    const grid = [Math.round(t[0] / 0.5) * 0.5, Math.round(t[1] / 0.5) * 0.5];
    this.root.dataset.cameraZ = position[2].toFixed(4);
    this.root.dataset.gridX = grid[0].toFixed(2);
    this.post({ kind: "camera", position, target: t, grid });
  }

  /** Back to the first view: orbit, tilt, distance and pan as at the start. */
  reset(): void {
    this.yaw = -1.3; this.tilt = 0.35; this.dist = 4.0; this.pan = [0, 0];
    this.place();
  }

  private drag(): void {
    // orbit about the bicycle with the mouse: horizontal turns, vertical tilts, the wheel
    // zooms; shift- or right-drag pans. The target follows the rear frame, so a rolling
    // (Whipple) bicycle stays in view; the camera stays above the ground.
    let last: [number, number] | null = null;
    let panning = false;
    const el = this.el;
    el.addEventListener("contextmenu", (e) => e.preventDefault());
    el.addEventListener("pointerdown", (e) => {
      last = [e.clientX, e.clientY];
      panning = e.shiftKey || e.button === 2;
      el.setPointerCapture(e.pointerId);
    });
    el.addEventListener("pointerup", () => { last = null; });
    el.addEventListener("pointermove", (e) => {
      if (!last) return;
      const dx = e.clientX - last[0], dy = e.clientY - last[1];
      last = [e.clientX, e.clientY];
      if (panning) {  // move the look-at point across the ground, as the screen shows it
        const a = this.yaw + (this.followHeading ? this.heading : 0);
        const k = this.dist * 0.0015;
        this.pan[0] += k * (-dx * Math.sin(a) + dy * Math.cos(a));
        this.pan[1] += k * (dx * Math.cos(a) + dy * Math.sin(a));
      } else {
        this.yaw -= dx * 0.01;
        // above the ground: the lowest tilt keeps the camera over z = 0 at any distance
        this.tilt = Math.max(0.03, Math.min(1.45, this.tilt + dy * 0.01));
      }
      this.place();
    });
    el.addEventListener("wheel", (e) => {
      e.preventDefault();
      this.dist = Math.max(1.2, Math.min(20, this.dist * (e.deltaY > 0 ? 1.1 : 0.9)));
      this.place();
    }, { passive: false });
  }

  /** Build the bicycle from its parts (design frame at rest), and the lines between links. */
  setParts(parts: ScenePart[], ties: SceneTie[] = []): void {
    this.parts = [parts, ties];
    this.root.dataset.ties = String(ties.length);
    this.post({ kind: "parts", parts, ties });
  }

  /** Show a run's motion; with a course, the course on the ground under it (else none). */
  setMotion(scene: SceneJson, course: CourseGround | null = null): void {
    this.setParts(scene.parts, scene.ties ?? []);
    this.setCourse(course);
    this.motions = scene.motions;
    this.time = scene.time;
    this.postMotions();
    this.show(0);
  }

  /** The motions as one array (frame, link, 4×4 row by row), handed over without a copy. */
  private postMotions(): void {
    const links = this.motions[0]?.length ?? 0;
    const flat = new Float64Array(this.motions.length * links * 16);
    this.motions.forEach((frame, k) => frame.forEach((a, i) => flat.set(a, 16 * (k * links + i))));
    this.post({ kind: "motions", motions: flat, links }, [flat.buffer]);
  }

  show(frame: number): void {
    if (!this.motions.length) { this.place(); return; }
    this.frame = Math.max(0, Math.min(this.motions.length - 1, frame));
    const r = this.motions[this.frame][0];
    this.target = [0.5 + r[3], r[7], 0.5];  // follow the rear frame over the ground
    this.heading = Math.atan2(r[4], r[0]);  // its x axis's direction in the ground plane
    this.post({ kind: "frame", frame: this.frame });
    this.place();
  }

  /** Show the bicycle at rest: its parts, no run's motion, no course. */
  rest(parts: ScenePart[], ties: SceneTie[] = []): void {
    this.setParts(parts, ties);
    const links = Math.max(0, ...parts.map((p) => p.link)) + 1;
    const eye = [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1];
    this.motions = [Array.from({ length: links }, () => eye)];
    this.time = [0];
    this.postMotions();
    this.setCourse(null);
    this.show(0);
  }

  /** Draw a course on the ground (null: none). */
  setCourse(course: CourseGround | null): void {
    this.course = course;
    this.root.dataset.course = course ? String(course.x.length) : "";
    this.post({ kind: "course", course });
  }

  /** Whether the motion shown is a course's (its ground drawn). */
  get onCourse(): boolean { return this.course !== null; }

  get canvas(): HTMLCanvasElement { return this.el; }
}
