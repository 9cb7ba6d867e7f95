// The bicycle in 3D (three.js): its parts, moved by the run's link motions, drawn from a camera
// the page places. It runs in a worker on an OffscreenCanvas (view3d.worker.ts), so that the
// WebGL context, the shaders (compiled in software GL: 0.4-0.5 s here) and every frame stay off
// the page's thread; or on the page itself where a worker cannot draw (view3d.ts).
import * as THREE from "three";
import type { ScenePart, SceneTie } from "./api";
import { corridorEdges } from "./ground";

/** What the page sends (main thread → scene), one message each. */
export type SceneMessage =
  | { kind: "size"; width: number; height: number; ratio: number }
  | { kind: "parts"; parts: ScenePart[]; ties: SceneTie[] }
  | { kind: "motions"; motions: Float64Array; links: number }
  | { kind: "frame"; frame: number }
  | { kind: "camera"; position: number[]; target: number[]; grid: number[] }
  | { kind: "course"; course: CourseGround | null };

/** A course on the ground, in the design frame (x forward, y left; m): its centre line, the
 * corridor's half width and the cones. */
export interface CourseGround { x: number[]; y: number[]; halfWidth: number; cones: [number, number][] }

const raf: (f: () => void) => void = typeof requestAnimationFrame === "function"
  ? (f) => requestAnimationFrame(f) : (f) => setTimeout(f, 16);

export class Scene3D {
  private renderer: THREE.WebGLRenderer | null = null;
  private scene = new THREE.Scene();
  private camera = new THREE.PerspectiveCamera(35, 1, 0.05, 200);
  private grid = new THREE.GridHelper(20, 40, 0x889aab, 0xb8c6d3);
  private course: THREE.Group | null = null;
  private groups: THREE.Group[] = [];
  private ties: { tie: SceneTie; line: THREE.Line }[] = [];
  private motions: Float64Array = new Float64Array(0);
  private links = 0;
  private frame = 0;
  private size: [number, number, number] = [600, 340, 1];
  private pending = false;

  /** `drawn`: called after each frame drawn (the page counts them). */
  constructor(private canvas: HTMLCanvasElement | OffscreenCanvas, private drawn: () => void) {
    this.camera.up.set(0, 0, 1);  // the design frame: z up
    this.scene.background = new THREE.Color("#dfe8f0");
    this.scene.add(new THREE.HemisphereLight(0xffffff, 0x8899aa, 2.0));
    const sun = new THREE.DirectionalLight(0xffffff, 1.6);
    sun.position.set(2, -3, 5);
    this.scene.add(sun);
    this.grid.rotation.x = Math.PI / 2;  // lie in the ground plane z = 0
    this.scene.add(this.grid);
  }

  handle(m: SceneMessage): void {
    switch (m.kind) {
      case "size":
        this.size = [m.width, m.height, m.ratio];
        this.camera.aspect = m.width / m.height;
        this.camera.updateProjectionMatrix();
        this.renderer?.setPixelRatio(m.ratio);
        this.renderer?.setSize(m.width, m.height, false);
        break;
      case "parts": this.setParts(m.parts, m.ties); break;
      case "motions": this.motions = m.motions; this.links = m.links; this.show(0); break;
      case "frame": this.show(m.frame); break;
      case "course": this.setCourse(m.course); break;
      case "camera":
        this.camera.position.set(m.position[0], m.position[1], m.position[2]);
        this.camera.lookAt(m.target[0], m.target[1], m.target[2]);
        this.grid.position.set(m.grid[0], m.grid[1], 0);
        break;
    }
    this.render();
  }

  /** Build the bicycle from its parts (design frame at rest), and the lines between links. */
  private setParts(parts: ScenePart[], ties: SceneTie[]): void {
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
  }

  /** The course on the ground: the centre line, the corridor's edges and the cones. */
  private setCourse(c: CourseGround | null): void {
    if (this.course) this.scene.remove(this.course);
    this.course = null;
    if (!c || c.x.length < 2) return;
    const group = new THREE.Group();
    group.name = "course";
    const line = (pts: THREE.Vector3[], color: number, name: string) => {
      const l = new THREE.Line(new THREE.BufferGeometry().setFromPoints(pts), new THREE.LineBasicMaterial({ color }));
      l.name = name;
      group.add(l);
    };
    const z = 0.003;  // just above the grid
    line(c.x.map((x, i) => new THREE.Vector3(x, c.y[i], z)), 0xd9480f, "centre line");
    corridorEdges(c.x, c.y, c.halfWidth).forEach((edge, k) => {  // the corridor's edges
      line(edge.x.map((x, i) => new THREE.Vector3(x, edge.y[i], z)), 0x6b7b8c, k ? "right edge" : "left edge");
    });
    const coneGeometry = new THREE.ConeGeometry(0.12, 0.4, 16).rotateX(Math.PI / 2).translate(0, 0, 0.2);
    const coneMaterial = new THREE.MeshStandardMaterial({ color: "#ff7f0e", roughness: 0.5 });
    for (const [x, y] of c.cones) {
      const cone = new THREE.Mesh(coneGeometry, coneMaterial);
      cone.position.set(x, y, 0);
      cone.name = "cone";
      group.add(cone);
    }
    this.course = group;
    this.scene.add(group);
  }

  private show(frame: number): void {
    const frames = this.links ? this.motions.length / (16 * this.links) : 0;
    if (!frames) return;
    this.frame = Math.max(0, Math.min(frames - 1, frame));
    const at = (link: number) => this.motions.subarray(16 * (this.frame * this.links + link),
      16 * (this.frame * this.links + link + 1));
    this.groups.forEach((g, i) => {
      if (i >= this.links) return;
      const a = at(i);
      g.matrix.set(a[0], a[1], a[2], a[3], a[4], a[5], a[6], a[7], a[8], a[9], a[10], a[11], a[12], a[13], a[14], a[15]);
      g.matrixWorldNeedsUpdate = true;
    });
    // each tie's ends move with their own links: the line stretches between them
    for (const { tie, line } of this.ties) {
      const ends = [tie.from, tie.to].map(({ link, point }) => {
        const [x, y, z] = point;
        if (link >= this.links) return new THREE.Vector3(x, y, z);
        const a = at(link);
        return new THREE.Vector3(a[0] * x + a[1] * y + a[2] * z + a[3],
          a[4] * x + a[5] * y + a[6] * z + a[7], a[8] * x + a[9] * y + a[10] * z + a[11]);
      });
      line.geometry.setFromPoints(ends);
    }
  }

  /** Make the WebGL context now (it throws where there is none); else at the first frame. */
  start(): void {
    if (this.renderer) return;
    this.renderer = new THREE.WebGLRenderer({ canvas: this.canvas, antialias: true, preserveDrawingBuffer: true });
    this.renderer.setPixelRatio(this.size[2]);
    this.renderer.setSize(this.size[0], this.size[1], false);
  }

  /** Draw at the next frame (once, however many changes come before it). */
  private render(): void {
    if (this.pending) return;
    this.pending = true;
    raf(() => {
      this.pending = false;
      // on the page, made at the first frame drawn: a WebGL context takes 50-170 ms in
      // software GL, which then overlaps the page's first requests
      this.start();
      this.renderer!.render(this.scene, this.camera);
      this.drawn();
    });
  }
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
  const font = "600 28px system-ui, sans-serif";
  const measure = new OffscreenCanvas(1, 1).getContext("2d")!;  // in a worker as on the page
  measure.font = font;
  const canvas = new OffscreenCanvas(Math.ceil(measure.measureText(text).width) + 16, 40);
  const ctx = canvas.getContext("2d")!;
  ctx.font = font;
  ctx.fillStyle = "rgba(255,255,255,0.8)";
  ctx.fillRect(0, 0, canvas.width, canvas.height);
  ctx.fillStyle = "#1d2b36";
  ctx.textBaseline = "middle";
  ctx.fillText(text, 8, canvas.height / 2);
  const texture = new THREE.CanvasTexture(canvas as unknown as HTMLCanvasElement);
  const sprite = new THREE.Sprite(new THREE.SpriteMaterial({ map: texture, depthTest: false, transparent: true }));
  sprite.renderOrder = 10;  // after the translucent bodies: over them
  const h = 0.1;
  sprite.scale.set(h * canvas.width / canvas.height, h, 1);
  sprite.name = `label: ${text}`;
  return sprite;
}
