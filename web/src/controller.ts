// The controller panel: the controller the run and the eigenvalue view use, and its design.
import { api, ApiError, type DesignJson } from "./api";
import { parseValue } from "./form";
import { runSpeed } from "./models";
import { $, page } from "./page";

/** The controller chosen in the run panel, as the API takes it (blank fields left out). */
export function controllerSpec(): Record<string, unknown> {
  const spec: Record<string, unknown> = {};
  document.querySelectorAll<HTMLInputElement | HTMLSelectElement>("[data-ctrl]").forEach((el) => {
    const key = el.dataset.ctrl!;
    if (el instanceof HTMLSelectElement) spec[key] = el.value;
    else if (el.value.trim() !== "") spec[key] = parseValue(el.value);
  });
  document.querySelectorAll<HTMLInputElement>("[data-ctrl-list]").forEach((el) => {
    if (el.value.trim() !== "") spec[el.dataset.ctrlList!] = el.value.split(",").map(parseValue);
  });
  // a leaning rider's hip: its LQR choice and limit count only while the rider leans
  const leaning = document.body.classList.contains("leaning");
  const limits = [...document.querySelectorAll<HTMLInputElement>("[data-ctrl-limit]")]
    .filter((el) => leaning || !el.closest(".rider-only")).map((el) => el.value.trim());
  if (limits.some((v) => v !== "")) spec.limits = limits.map((v) => (v === "" ? 1e9 : parseValue(v)));
  const chosen = ($("ctrl-actuators") as HTMLSelectElement).value;
  if (leaning && chosen) spec.actuators = chosen.split(",");
  if (!leaning && spec.actuator === "rider_lean") spec.actuator = "steer";
  return spec;
}

/** The PID-only fields, and the Design button: the controller's gains and eigenvalues. */
export function setupController(): void {
  const pidOnly = () => document.body.classList.toggle("pid", (document.querySelector("[data-ctrl='kind']") as HTMLSelectElement).value === "pid");
  document.querySelector("[data-ctrl='kind']")!.addEventListener("change", pidOnly);
  pidOnly();
  $("design").addEventListener("click", async () => {
    const out = $("design-out");
    const spec = controllerSpec();
    if (spec.kind === "none") spec.kind = "lqr";
    try {
      const speed = (spec.design_speed as number | undefined) ?? runSpeed();
      const d = await api<DesignJson>("/api/control/design", { bicycle: page.form.value, model: ($("model") as HTMLSelectElement).value, controller: spec, speed });
      // a number the server could not make finite comes as null: shown as such, not thrown on
      const num = (v: number | null, digits = 3) => (v == null ? "non-finite" : v.toFixed(digits));
      const rows = d.gains.length > 3 ? ["lean", "steer", "wheel", "hip"] : ["lean", "steer", "wheel"];
      const cols = d.gains.length > 3 ? ["lean", "steer", "lean rate", "steer rate", "∫lean", "rider lean", "its rate"] : ["lean", "steer", "lean rate", "steer rate", "∫lean"];
      const eig = (re: number | null, im: number | null) => `${num(re)}${im ? (im > 0 ? "+" : "") + num(im) + "i" : ""}`;
      const openReal = d.open_loop.real.filter((v): v is number => v != null);
      const modulus = d.sampled.real.map((r, i) => Math.hypot(r ?? NaN, d.sampled.imag[i] ?? 0));
      const verdict = document.createElement("p");
      verdict.className = `verdict ${d.sampled_stable && (d.attraction ?? 1) > 0.0175 ? "ok" : "bad"}`;
      verdict.textContent = d.verdict;
      const table = document.createElement("table");
      table.className = "gains";
      const caption = document.createElement("p");
      caption.className = "eigen";
      caption.textContent = `${d.name}: gains K / (N m per rad, rad/s, rad s); rows torques, columns states`;
      table.innerHTML = `<tr><th></th>${cols.map((c) => `<th>${c}</th>`).join("")}</tr>` +
        d.gains.map((r, i) => `<tr><th>${rows[i] ?? ""}</th>${r.map((v) => `<td>${num(v)}</td>`).join("")}</tr>`).join("");
      const wrap = document.createElement("div");
      wrap.className = "gains-wrap";
      wrap.append(table);
      const eigen = document.createElement("p");
      eigen.className = "eigen";
      eigen.textContent = `continuous closed loop λ / (1/s): ${d.closed_loop.real.map((r, i) => eig(r, d.closed_loop.imag[i])).join(", ")} — ${d.stable ? "all Re λ < 0" : "NOT all Re λ < 0"}. ` +
        `Sampled (every ${d.period * 1e3} ms${d.delay ? `, delay ${d.delay} periods` : ""}) |z|: ${modulus.map((m) => m.toFixed(4)).join(", ")}. ` +
        `Open loop, largest Re λ ${openReal.length ? Math.max(...openReal).toFixed(3) : "non-finite"} 1/s.`;
      out.replaceChildren(verdict, caption, wrap, eigen);
      out.dataset.stable = String(d.sampled_stable);
      out.dataset.attraction = String(d.attraction ?? "");
    } catch (e) { out.textContent = e instanceof ApiError ? e.fields().map((f) => `${f.loc.join(".")}: ${f.msg}`).join("\n") || e.message : String(e); }
  });
}
