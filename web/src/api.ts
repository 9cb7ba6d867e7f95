// The JSON API of robi.interfaces.web.app. Every call resolves to the parsed body or throws ApiError.
// An interface marked "(OpenAPI: Name)" mirrors that schema of /openapi.json (the server's
// robi.interfaces.web.answers): the same fields, the same optional ones
// (tests/interfaces/test_api_types.py checks them).

export interface FieldError { loc: (string | number)[]; msg: string; type?: string }

export class ApiError extends Error {
  constructor(public status: number, public detail: unknown) {
    super(typeof detail === "string" ? detail : JSON.stringify(detail));
  }
  /** Field-level errors of a 422 answer (loc without the leading "body"). */
  fields(): FieldError[] {
    if (!Array.isArray(this.detail)) return [];
    return (this.detail as FieldError[]).map((e) => ({ ...e, loc: e.loc[0] === "body" ? e.loc.slice(1) : e.loc }));
  }
}

/** The server's state as the page last saw it: reachable or not, and the health's problem. */
export const server = { lost: false, problem: null as string | null, compiling: null as Compiling | null };
/** What the server compiles ahead (`/api/health`'s compiling): cases done of total, and now. */
export interface Compiling { done: number; total: number; what: string }

/** The compilation in words, for the banner and the run's status. */
export function compilingWords(c: Compiling): string {
  return `compiling ROBI's numerical code for this machine (once per version): ${c.done + 1} of ${c.total}${c.what ? ` (${c.what})` : ""}`;
}
let watching: number | undefined;

/** Show (or clear) the banner for a server that cannot be reached or says it has a problem. */
function showBanner(): void {
  const el = document.getElementById("banner");
  if (!el) return;
  const text = server.lost
    ? "The ROBI server cannot be reached: it may have stopped. Start it again (make run, or robi serve in a terminal); this page keeps what you entered and goes on when the server is back."
    : server.problem ? `The server says: ${server.problem}`
      : server.compiling ? `The server is ${compilingWords(server.compiling)}; a run started meanwhile waits for it (its time limit starts after).` : "";
  el.textContent = text;
  el.hidden = !text;
  el.classList.toggle("lost", server.lost);
  document.body.dataset.compiling = server.compiling ? `${server.compiling.done}/${server.compiling.total}` : "";
}

/** Ask the server's health now, then every few seconds while it is lost or has a problem. */
export async function checkHealth(): Promise<void> {
  try {
    const res = await fetch("/api/health");
    const body = res.ok ? await res.json() as { ok: boolean; problem: string | null; compiling?: Compiling | null } : null;
    server.lost = false;
    server.problem = body && !body.ok ? body.problem : null;
    server.compiling = body?.compiling ?? null;
  } catch {
    server.lost = true;
  }
  showBanner();
  window.clearTimeout(watching);
  watching = window.setTimeout(checkHealth, server.compiling ? 1000 : server.lost || server.problem ? 2000 : 15000);
}

/** fetch, where a lost server is said on the banner and thrown in words (not "Failed to fetch"). */
async function reach(path: string, init: RequestInit): Promise<Response> {
  try {
    const res = await fetch(path, init);
    if (server.lost) { server.lost = false; void checkHealth(); }
    return res;
  } catch {
    if (!server.lost) { server.lost = true; showBanner(); void checkHealth(); }
    throw new ApiError(0, "the server cannot be reached (see the note at the top of the page)");
  }
}

export async function api<T>(path: string, body?: unknown, method?: string): Promise<T> {
  const init: RequestInit = { method: method ?? (body === undefined ? "GET" : "POST") };
  if (body !== undefined) {
    init.headers = { "content-type": "application/json" };
    init.body = JSON.stringify(body);
  }
  let res = await reach(path, init);
  // the server runs a few analyses at once and says when to come back (429, Retry-After): the
  // page's own requests (live eigenvalues, the drawing, a design) then wait their turn
  for (let tries = 0; res.status === 429 && tries < 8; tries++) {
    const wait = Math.min(Number(res.headers.get("retry-after")) || 1, 5);
    await new Promise((done) => setTimeout(done, wait * 1000));
    res = await reach(path, init);
  }
  const text = await res.text();
  let parsed: unknown = text;
  try { parsed = text ? JSON.parse(text) : null; } catch { /* not JSON */ }
  if (!res.ok) {
    const detail = parsed && typeof parsed === "object" && "detail" in (parsed as object) ? (parsed as { detail: unknown }).detail : parsed;
    throw new ApiError(res.status, detail);
  }
  return parsed as T;
}

/** A registered model (`GET /api/models`, robi.models): the GUI's model list and start field
 * (OpenAPI: ModelInfo). */
export interface ModelInfo {
  kind: string; title: string; description: string;
  start: { name: string; units: "m/s" | "rad/s"; label: string; default: number };
  capabilities: string[]; figure: string; scene: boolean; run_defaults: Record<string, unknown>;
  steer_limit?: number | null;
}
/** A link's mass (kg), COM (m) and inertia (kg m²) (OpenAPI: Link). */
export interface Link { name: string; mass: number; com: number[]; com_design: number[]; inertia: number[][] }
export interface ScenePart {
  name: string; link: number; kind: string; colour: string; pose: number[];
  radius?: number; length?: number; outer_radius?: number; inner_radius?: number; size?: number[]; radii?: number[];
}
/** A bicycle's links, parts and 3D scene at rest (OpenAPI: Properties). */
export interface Properties { name: string; links: Link[]; parts: { name: string; link: number; mass: number; material: string }[]; total_mass: number; rider_mass: number | null; scene: ScenePart[]; ties: SceneTie[]; trail: number; head_angle: number; links_only: boolean; units: Record<string, string> }
/** A stored run; a list's rows have no request (OpenAPI: RunRow). */
export interface RunRow { id: string; name: string; model: string; status: string; message: string; progress: number; created: number; summary: Record<string, unknown>; request?: Record<string, unknown> }
/** An array as the server packs it (`encoding=base64`): little-endian float64, C order
 * (OpenAPI: Packed). */
export interface Packed { dtype: "<f8"; shape: number[]; base64: string }
/** (OpenAPI: Variable) */
export interface VariableJson { dims: string[]; units: string; long_name: string; values: Packed }
/** A run's outputs as the page asks for them, packed (OpenAPI: RunData). */
export interface RunDataJson { id: string; time: Packed; labels: Record<string, string[]>; variables: Record<string, VariableJson>; attrs: Record<string, unknown>; samples: number }
/** A run's variable, one column a curve (a (time, joint) torque: one column per joint); NaN as
 * null (a gap in the plot). */
export interface Variable { dims: string[]; units: string; long_name: string; columns: (Float64Array | (number | null)[])[] }
export interface RunData { id: string; time: Float64Array; labels: Record<string, string[]>; variables: Record<string, Variable>; attrs: Record<string, unknown>; samples: number }

function unpack(p: Packed): Float64Array {
  const bytes = atob(p.base64);
  const view = new DataView(new ArrayBuffer(bytes.length));
  for (let i = 0; i < bytes.length; i++) view.setUint8(i, bytes.charCodeAt(i));
  const out = new Float64Array(bytes.length / 8);
  for (let i = 0; i < out.length; i++) out[i] = view.getFloat64(8 * i, true);
  return out;
}

function gaps(c: Float64Array): Float64Array | (number | null)[] {
  return c.some(Number.isNaN) ? Array.from(c, (x) => (Number.isNaN(x) ? null : x)) : c;
}

/** A run's outputs for the plots: at most `maxPoints` samples, sent packed (a third of the
 * bytes of number lists, and nothing printed or parsed digit by digit). With `wait` (s), a
 * run still going is waited for until its results are computed, before they are saved. */
export async function runData(id: string, maxPoints: number, wait = 0): Promise<RunData> {
  // wait (s): a run still going is waited for until its results are computed (long poll)
  const d = await api<RunDataJson>(`/api/runs/${id}/data?max_points=${maxPoints}&encoding=base64${wait > 0 ? `&wait=${wait}` : ""}`);
  const variables: Record<string, Variable> = {};
  for (const [name, v] of Object.entries(d.variables)) {
    const flat = unpack(v.values);
    const width = v.values.shape.length === 2 ? v.values.shape[1] : 1;
    const columns = Array.from({ length: width }, (_, j) => {
      if (width === 1) return gaps(flat);
      const c = new Float64Array(flat.length / width);
      for (let k = 0; k < c.length; k++) c[k] = flat[k * width + j];
      return gaps(c);
    });
    variables[name] = { dims: v.dims, units: v.units, long_name: v.long_name, columns };
  }
  return { ...d, time: unpack(d.time), variables };
}
/** A line between points on two links (a leaning rider's arm), design frame at rest (m). */
export interface SceneTie { name: string; from: { link: number; point: number[] }; to: { link: number; point: number[] } }
/** (OpenAPI: Scene) */
export interface SceneJson { time: number[]; parts: ScenePart[]; motions: number[][][]; ties: SceneTie[] }
/** A self-stable speed range (m/s) and the modes that cross at its ends (OpenAPI:
 * StabilityRange). */
export interface StabilityRange { from: number; to: number; from_mode: string; to_mode: string }
/** One model's eigenvalues against speed (`/api/stability`'s `models`) (OpenAPI: StabilityModel). */
export interface StabilityModel { kind: string; title: string; real: (number | null)[][]; imag: (number | null)[][]; stable: StabilityRange[]; modes: string[] | null; notes: string }
/** Eigenvalues against speed of every model (OpenAPI: Stability). */
export interface StabilityJson { speed: number[]; wheel_rate: number[]; models: StabilityModel[]; explanation: string; closed_loop_real?: (number | null)[][]; closed_loop_name?: string; closed_loop_model?: string }
/** Eigenvalues (1/s), a non-finite part as null (OpenAPI: Eigenvalues). */
export interface Eigenvalues { real: (number | null)[]; imag: (number | null)[] }
/** A controller's design (`POST /api/control/design`): its gains and eigenvalues (OpenAPI:
 * Design). */
export interface DesignJson { name: string; gains: (number | null)[][]; closed_loop: Eigenvalues; open_loop: Eigenvalues; stable: boolean; sampled: Eigenvalues; sampled_stable: boolean | null; period: number; delay: number; attraction?: number | null; attraction_max: number; verdict: string }
/** A steady turn (SI, rad) and its eigenvalues (`POST /api/turn`) (OpenAPI: Turn). */
export interface TurnJson { speed: number; lean: number; steer: number; pitch: number; steer_torque: number; yaw_rate: number; radius: number | null; lateral_acceleration: number; rider_lean: number | null; hip_torque: number | null; wheel_acceleration: number; residual: number; eigenvalues: Eigenvalues; stable: boolean }
/** The hands-free circles (`POST /api/turn/hands-free`): rad, m/s, m by point (OpenAPI:
 * HandsFree). */
export interface HandsFreeJson { lean: number[]; steer: number[]; speed: number[]; radius: (number | null)[]; start_speed: number; folds: number[]; stopped: string; growth_rate: (number | null)[] }
/** A steer-torque map, by lean then speed; null where no turn (OpenAPI: TurnMap). */
export interface TurnMapJson { speed: number[]; lean: number[]; steer_torque: (number | null)[][]; growth_rate: (number | null)[][]; reversal_speed: (number | null)[]; failed: number }
/** A bundled course (`GET /api/courses`) (OpenAPI: CourseInfo). */
export interface CourseInfo { name: string; description: string; toml: string; x: number[]; y: number[]; half_width: number; cones: Cone[] }
/** A slalom's cone: where it stands (m, ground axes) and the side it is passed on. */
export interface Cone { x: number; y: number; pass_on: string }
/** A course ridden (`POST /api/course`): the centre line, the track and lateral error (m),
 * the results (OpenAPI: CourseRide). */
export interface CourseRideJson { course: string; course_x: number[]; course_y: number[]; half_width: number; cones: Cone[]; time: number[]; x: number[]; y: number[]; lateral_error: number[]; course_s: number[]; finished: boolean; message: string; lateral_rms: number; lateral_max: number; heading_max: number; peak_torques: Record<string, number>; scene?: SceneJson | null }
/** An optimal manoeuvre solved: nodes (SI, rad), torques (N m), how it ended (OpenAPI: OptimalResult). */
export interface OptimalResultJson { success: boolean; status: string; message: string; cost: number; iterations: number; solve_time: number; violation: number; replay_error: number; time: number[]; x: number[]; y: number[]; lean: number[]; steer: number[]; speed: number[]; torques: Record<string, number[]>; course_x: number[]; course_y: number[]; half_width: number | null; cones: Cone[]; controller_x: number[]; controller_y: number[]; scene?: SceneJson | null }
/** An optimisation's state, its iterations so far, its result once ended (OpenAPI: OptimalJob). */
export interface OptimalJobJson { id: string; status: "queued" | "running" | "done" | "failed" | "cancelled"; iteration: number; cost: number | null; violation: number | null; history: number[][]; message: string; result?: OptimalResultJson | null }
