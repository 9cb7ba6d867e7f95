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
      const fmt = (v: number | null) => num(v).padStart(9);
      const axes = d.gains.length > 3
        ? "rows lean, steer, wheel, hip torque; columns lean, steer, rates, ∫lean, rider lean, its rate"
        : "rows lean, steer, wheel torque; columns lean, steer, rates, ∫lean";
      const eig = (re: number | null, im: number | null) => `${num(re)}${im ? (im > 0 ? "+" : "") + num(im) + "i" : ""}`;
      const openReal = d.open_loop.real.filter((v): v is number => v != null);
      out.textContent = `${d.name}\nK (${axes}):\n` +
        d.gains.map((r) => r.map(fmt).join(" ")).join("\n") +
        `\nclosed-loop eigenvalues / (1/s): ${d.closed_loop.real.map((r, i) => eig(r, d.closed_loop.imag[i])).join(", ")}` +
        `\n${d.stable ? "stable" : "NOT stable"}; open-loop largest Re λ ${openReal.length ? Math.max(...openReal).toFixed(3) : "non-finite"} 1/s`;
      out.dataset.stable = String(d.stable);
    } catch (e) { out.textContent = e instanceof ApiError ? e.fields().map((f) => `${f.loc.join(".")}: ${f.msg}`).join("\n") || e.message : String(e); }
  });
}
