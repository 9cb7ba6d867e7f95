// The bicycle in 3D (three.js), built from its parts and moved by the run's link motions.
import * as THREE from "three";
import type { SceneJson, ScenePart, SceneTie } from "./api";

export class View3D {
  // made at the first frame drawn, not with the page: creating a WebGL context takes 50-170 ms
  // (software GL), which then overlaps the page's first requests instead of delaying them
  private renderer: THREE.WebGLRenderer | null = null;
  private readonly el = document.createElement("canvas");
  private size: [number, number] = [600, 340];
  private pending = false;
  private scene = new THREE.Scene();
  private camera: THREE.PerspectiveCamera;
  private groups: THREE.Group[] = [];
  private motions: number[][][] = [];
  private ties: { tie: SceneTie; line: THREE.Line }[] = [];
  time: number[] = [];
  frame = 0;

  constructor(private root: HTMLElement) {
    root.appendChild(this.el);
    this.camera = new THREE.PerspectiveCamera(35, 1, 0.05, 200);
    this.camera.up.set(0, 0, 1);  // the design frame: z up
    this.camera.position.set(1.0, -3.6, 1.6);
    this.camera.lookAt(0.5, 0, 0.5);
    this.scene.background = new THREE.Color("#dfe8f0");
    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x8899aa, 2.0));
    const sun = new THREE.DirectionalLight(0xffffff, 1.6);
    sun.position.set(2, -3, 5);
    this.scene.add(sun);
    const grid = new THREE.GridHelper(20, 40, 0x889aab, 0xb8c6d3);
    grid.rotation.x = Math.PI / 2;  // lie in the ground plane z = 0
    this.scene.add(grid);
    this.grid = grid;
    new ResizeObserver(() => this.resize()).observe(root);
    this.resize();
    this.drag();
  }

  private resize(): void {
    const w = this.root.clientWidth || 600, h = this.root.clientHeight || 340;
    this.size = [w, h];
    if (this.renderer) this.renderer.setSize(w, h);
    else Object.assign(this.el.style, { width: `${w}px`, height: `${h}px` });  // its place, already
    this.camera.aspect = w / h;
    this.camera.updateProjectionMatrix();
    this.render();
  }

  private grid!: THREE.GridHelper;
  private target = new THREE.Vector3(0.5, 0, 0.5);  // the rear frame's place (followed)
  private pan = new THREE.Vector3();  // the user's offset from it, in the ground plane
  private heading = 0;  // the rear frame's heading (rad), for a camera that turns with it
  followHeading = false;
  private place: () => void = () => undefined;
  /** Back to the first view: orbit, tilt, distance and pan as at the start. */
  reset: () => void = () => undefined;

  private drag(): void {
    // orbit about the bicycle with the mouse: horizontal turns, vertical tilts, the wheel
    // zooms; shift- or right-drag pans. The target follows the rear frame, so a rolling
    // (Whipple) bicycle stays in view; the camera stays above the ground.
    let last: [number, number] | null = null;
    let panning = false;
    const start = { yaw: -1.3, tilt: 0.35, dist: 4.0 };
    let { yaw, tilt, dist } = start;
    const place = () => {
      const t = this.target.clone().add(this.pan);
      const a = yaw + (this.followHeading ? this.heading : 0);
      this.camera.position.set(t.x + dist * Math.cos(tilt) * Math.cos(a), t.y + dist * Math.cos(tilt) * Math.sin(a), t.z + dist * Math.sin(tilt));
      this.camera.lookAt(t);
      // the ground goes with the bicycle (in whole cells, so it does not seem to slide)
      this.grid.position.set(Math.round(t.x / 0.5) * 0.5, Math.round(t.y / 0.5) * 0.5, 0);
      this.root.dataset.cameraZ = this.camera.position.z.toFixed(4);
      this.root.dataset.gridX = this.grid.position.x.toFixed(2);
      this.render();
    };
    this.place = place;
    this.reset = () => { ({ yaw, tilt, dist } = start); this.pan.set(0, 0, 0); place(); };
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
        const a = yaw + (this.followHeading ? this.heading : 0);
        const k = dist * 0.0015;
        this.pan.x += k * (-dx * Math.sin(a) + dy * Math.cos(a));
        this.pan.y += k * (dx * Math.cos(a) + dy * Math.sin(a));
      } else {
        yaw -= dx * 0.01;
        // above the ground: the lowest tilt keeps the camera over z = 0 at any distance
        tilt = Math.max(0.03, Math.min(1.45, tilt + dy * 0.01));
      }
      place();
    });
    el.addEventListener("wheel", (e) => { e.preventDefault(); dist = Math.max(1.2, Math.min(20, dist * (e.deltaY > 0 ? 1.1 : 0.9))); place(); }, { passive: false });
    place();
  }

  /** Build the bicycle from its parts (design frame at rest), and the lines between links. */
  setParts(parts: ScenePart[], ties: SceneTie[] = []): void {
    for (const g of this.groups) this.scene.remove(g);
    for (const t of this.ties) this.scene.remove(t.line);
    this.ties = ties.map((tie) => {
      const geometry = new THREE.BufferGeometry().setFromPoints(
        [new THREE.Vector3(...tie.from.point), new THREE.Vector3(...tie.to.point)]);
      const line = new THREE.Line(geometry, new THREE.LineBasicMaterial({ color: 0x8a4b2a }));
      line.name = tie.name;
      this.scene.add(line);
      return { tie, line };
    });
    this.root.dataset.ties = String(this.ties.length);
    const n = Math.max(0, ...parts.map((p) => p.link)) + 1;
    this.groups = Array.from({ length: n }, () => {
      const g = new THREE.Group();
      g.matrixAutoUpdate = false;
      this.scene.add(g);
      return g;
    });
    for (const part of parts) {
      const mesh = partMesh(part);
      if (mesh) this.groups[part.link].add(mesh);
    }
    this.render();
  }

  setMotion(scene: SceneJson): void {
    this.setParts(scene.parts, scene.ties ?? []);
    this.motions = scene.motions;
    this.time = scene.time;
    this.show(0);
  }

  show(frame: number): void {
    if (!this.motions.length) { this.render(); return; }
    this.frame = Math.max(0, Math.min(this.motions.length - 1, frame));
    const m = this.motions[this.frame];
    this.groups.forEach((g, i) => {
      const a = m[i];
      if (!a) return;
      g.matrix.set(a[0], a[1], a[2], a[3], a[4], a[5], a[6], a[7], a[8], a[9], a[10], a[11], a[12], a[13], a[14], a[15]);
      g.matrixWorldNeedsUpdate = true;
    });
    // each tie's ends move with their own links: the line stretches between them
    for (const { tie, line } of this.ties) {
      const ends = [tie.from, tie.to].map(({ link, point }) => {
        const a = m[link];
        const [x, y, z] = point;
        return a ? new THREE.Vector3(a[0] * x + a[1] * y + a[2] * z + a[3],
          a[4] * x + a[5] * y + a[6] * z + a[7], a[8] * x + a[9] * y + a[10] * z + a[11])
          : new THREE.Vector3(x, y, z);
      });
      line.geometry.setFromPoints(ends);
    }
    const r = m[0];
    this.target.set(0.5 + r[3], r[7], 0.5);  // follow the rear frame over the ground
    this.heading = Math.atan2(r[4], r[0]);  // its x axis's direction in the ground plane
    this.place();
  }

  /** Draw at the next frame (once, however many changes come before it). */
  render(): void {
    if (this.pending) return;
    this.pending = true;
    requestAnimationFrame(() => {
      this.pending = false;
      if (!this.renderer) {
        this.renderer = new THREE.WebGLRenderer({ canvas: this.el, antialias: true, preserveDrawingBuffer: true });
        this.renderer.setPixelRatio(window.devicePixelRatio);
        this.renderer.setSize(...this.size);
      }
      this.renderer.render(this.scene, this.camera);
      this.root.dataset.drawn = String(Number(this.root.dataset.drawn ?? 0) + 1);  // frames drawn
    });
  }
  get canvas(): HTMLCanvasElement { return this.el; }
}

function partMesh(p: ScenePart): THREE.Object3D | null {
  const material = new THREE.MeshStandardMaterial({ color: p.colour, roughness: 0.6, metalness: 0.2 });
  let geometry: THREE.BufferGeometry;
  const obj = new THREE.Group();
  switch (p.kind) {
    case "tube":
    case "cylinder":
      geometry = new THREE.CylinderGeometry(p.radius!, p.radius!, p.length!, 16);
      geometry.rotateX(Math.PI / 2);  // three.js cylinders run along y; ours along local z
      break;
    case "ring": {
      const ro = p.outer_radius!, ri = p.inner_radius!;
      geometry = new THREE.TorusGeometry((ro + ri) / 2, Math.max((ro - ri) / 2, 0.006), 10, 48);
      // spokes, so that the wheel's spin shows
      for (const angle of [0, Math.PI / 3, (2 * Math.PI) / 3]) {
        const spoke = new THREE.Mesh(new THREE.BoxGeometry(2 * ri, 0.006, 0.006), new THREE.MeshStandardMaterial({ color: "#9aa3ab" }));
        spoke.rotation.z = angle;
        obj.add(spoke);
      }
      break;
    }
    case "box":
      geometry = new THREE.BoxGeometry(p.size![0], p.size![1], p.size![2]);
      break;
    case "sphere":
      geometry = new THREE.SphereGeometry(p.radius!, 16, 12);
      break;
    case "ellipsoid":
      geometry = new THREE.SphereGeometry(1, 24, 16);
      geometry.scale(p.radii![0], p.radii![1], p.radii![2]);
      material.transparent = true;
      material.opacity = 0.75;
      obj.add(label(p.name));  // what the ellipsoid stands for, at its centre
      break;
    default:
      return null;
  }
  obj.add(new THREE.Mesh(geometry, material));
  const a = p.pose;
  const m = new THREE.Matrix4().set(a[0], a[1], a[2], a[3], a[4], a[5], a[6], a[7], a[8], a[9], a[10], a[11], a[12], a[13], a[14], a[15]);
  obj.matrixAutoUpdate = false;
  obj.matrix.copy(m);
  obj.name = p.name;
  return obj;
}

/** A text label at its body's centre that always faces the camera and is never hidden. */
function label(text: string): THREE.Sprite {
  const canvas = document.createElement("canvas");
  const ctx = canvas.getContext("2d")!;
  const font = "600 28px system-ui, sans-serif";
  ctx.font = font;
  canvas.width = Math.ceil(ctx.measureText(text).width) + 16;
  canvas.height = 40;
  ctx.font = font;
  ctx.fillStyle = "rgba(255,255,255,0.8)";
  ctx.fillRect(0, 0, canvas.width, canvas.height);
  ctx.fillStyle = "#1d2b36";
  ctx.textBaseline = "middle";
  ctx.fillText(text, 8, canvas.height / 2);
  const sprite = new THREE.Sprite(new THREE.SpriteMaterial({ map: new THREE.CanvasTexture(canvas), depthTest: false, transparent: true }));
  sprite.renderOrder = 10;  // after the translucent bodies: over them
  const h = 0.1;
  sprite.scale.set(h * canvas.width / canvas.height, h, 1);
  sprite.name = `label: ${text}`;
  return sprite;
}
