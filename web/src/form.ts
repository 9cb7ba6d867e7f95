// A form generated from the bicycle's JSON Schema (pydantic's): objects become fieldsets,
// numbers and strings inputs, tuples rows of inputs, optional parts a check box. The values
// live in one object; the library checks them (422 messages land beside their fields).

type Schema = Record<string, any>;
type Json = any;

const HIDDEN = new Set(["yeadon_measurements", "yeadon_configuration", "materials"]);
// the bicycle as a cyclist sees it first; the model's own view (gravity, the three links in
// their DH frames, as the thesis' Table 2 gives them) in a collapsed "advanced" section
const CYCLIST = ["name", "description", "geometry", "frame", "components", "rider"];
const ADVANCED_TITLE = "advanced: gravity, and the links given directly in their DH frames (the thesis' Table 2)";

export class SchemaForm {
  value: Json = {};
  private defs: Record<string, Schema>;
  constructor(private root: HTMLElement, private schema: Schema, private onChange: () => void) {
    this.defs = schema.$defs ?? {};
  }

  set(value: Json): void {
    this.value = structuredClone(value);
    this.root.replaceChildren(this.object(this.schema, this.value, [], "bicycle", true));
  }

  /** Put the library's messages beside their fields; returns those with no field shown. */
  showErrors(errors: { loc: (string | number)[]; msg: string }[]): string[] {
    this.root.querySelectorAll(".field-error").forEach((e) => e.remove());
    this.root.querySelectorAll(".invalid").forEach((e) => e.classList.remove("invalid"));
    const unplaced: string[] = [];
    for (const err of errors) {
      const loc = err.loc[0] === "bicycle" ? err.loc.slice(1) : err.loc;
      const path = loc.filter((p) => typeof p === "string" || typeof p === "number").join(".");
      let el: Element | null = null;
      for (let n = loc.length; n > 0 && !el; n--) {
        el = this.root.querySelector(`[data-path="${loc.slice(0, n).join(".")}"]`);
      }
      const msg = cleanMessage(err.msg);
      if (!el) { unplaced.push(path ? `${path}: ${msg}` : msg); continue; }
      markInvalid(el, el.closest(".field") ?? el, msg);
    }
    return unplaced;
  }

  private resolve(s: Schema): Schema {
    if (s.$ref) return this.resolve(this.defs[s.$ref.split("/").pop()!]);
    return s;
  }

  private optional(s: Schema): Schema | null {
    const opts = s.anyOf as Schema[] | undefined;
    if (!opts || opts.length !== 2) return null;
    const other = opts.find((o) => o.type !== "null");
    return opts.some((o) => o.type === "null") && other ? other : null;
  }

  private object(s: Schema, value: Json, path: (string | number)[], title: string, open: boolean): HTMLElement {
    s = this.resolve(s);
    const fs = document.createElement("fieldset");
    fs.dataset.path = path.join(".");
    const legend = document.createElement("legend");
    legend.textContent = title;
    legend.addEventListener("click", () => fs.classList.toggle("collapsed"));
    fs.appendChild(legend);
    if (!open) fs.classList.add("collapsed");
    const entries = Object.entries<Schema>(s.properties ?? {}).filter(([key]) => !HIDDEN.has(key));
    const draw = (into: HTMLElement, list: [string, Schema][]) => {
      for (const [key, raw] of list) {
        const sub = [...path, key];
        const opt = this.optional(raw);
        into.appendChild(opt ? this.optionalField(key, raw, opt, value, sub) : this.field(key, raw, value, sub));
      }
    };
    if (path.length === 0) {  // the whole bicycle: the cyclist's view, then the advanced one
      const rank = (k: string) => (CYCLIST.includes(k) ? CYCLIST.indexOf(k) : CYCLIST.length);
      draw(fs, entries.filter(([k]) => CYCLIST.includes(k)).sort((a, b) => rank(a[0]) - rank(b[0])));
      const adv = document.createElement("fieldset");
      // closed for a bicycle built from parts; open when the links are all there is of it
      adv.className = value.frame || value.components ? "advanced collapsed" : "advanced";
      adv.dataset.section = "advanced";
      const title = document.createElement("legend");
      title.textContent = ADVANCED_TITLE;
      title.addEventListener("click", () => adv.classList.toggle("collapsed"));
      adv.appendChild(title);
      draw(adv, entries.filter(([k]) => !CYCLIST.includes(k)));
      fs.appendChild(adv);
    } else {
      draw(fs, entries);
    }
    return fs;
  }

  private optionalField(key: string, raw: Schema, inner: Schema, parent: Json, path: (string | number)[]): HTMLElement {
    const resolved = this.resolve(inner);
    if (resolved.type === "object" || resolved.properties) {
      const wrap = document.createElement("div");
      const label = document.createElement("label");
      const box = document.createElement("input");
      box.type = "checkbox";
      box.dataset.toggle = path.join(".");
      box.checked = parent[key] !== undefined && parent[key] !== null;
      label.append(box, ` ${raw.title ?? key}${raw.description ? ` — ${raw.description}` : ""}`);
      wrap.appendChild(label);
      const body = document.createElement("div");
      wrap.appendChild(body);
      // open when the user ticks it (they want to see what they added), else the rider only
      const draw = (open: boolean) => {
        body.replaceChildren();
        if (box.checked) {
          if (parent[key] == null) parent[key] = this.defaults(resolved);
          body.appendChild(this.object(resolved, parent[key], path, key, open));
        }
      };
      box.addEventListener("change", () => {
        if (!box.checked) delete parent[key];
        draw(true);
        this.onChange();
      });
      draw(key === "rider");
      return wrap;
    }
    return this.field(key, inner, parent, path, raw, true);
  }

  private defaults(s: Schema): Json {
    const out: Json = {};
    for (const [k, p] of Object.entries<Schema>(s.properties ?? {})) {
      if (p.default !== undefined && p.default !== null) out[k] = structuredClone(p.default);
    }
    return out;
  }

  private field(key: string, raw: Schema, parent: Json, path: (string | number)[], outer?: Schema, nullable = false): HTMLElement {
    const s = this.resolve(raw);
    if (s.type === "object" && s.properties) {
      if (parent[key] == null) parent[key] = this.defaults(s);
      return this.object(s, parent[key], path, key, path.length <= 1);  // geometry open
    }
    const row = document.createElement("div");
    row.className = "field";
    const label = document.createElement("span");
    const desc = (outer ?? raw).description ?? s.description;
    // the unit the schema gives; angles are shown and entered in degrees, stored in radians
    const unit: string | undefined = (outer ?? raw).unit ?? s.unit;
    const conv = unit === "rad" ? DEGREES : SAME;
    const shown = unit === "rad" ? "°" : unit;
    label.textContent = key.replaceAll("_", " ") + (shown && shown !== "1" ? ` / ${shown}` : "");
    if (desc) label.title = desc + (unit === "rad" ? " — entered here in degrees" : "");
    row.appendChild(label);
    if (s.type === "array" && s.prefixItems) {
      const tuple = document.createElement("div");
      tuple.className = "tuple";
      tuple.dataset.path = path.join(".");
      const n = s.prefixItems.length;
      const current: Json[] = Array.isArray(parent[key]) ? parent[key] : [];
      const inputs: HTMLInputElement[] = [];
      for (let i = 0; i < n; i++) {
        const inp = this.input(conv.show(current[i] ?? ""));
        inp.dataset.number = "1";
        if (unit) inp.dataset.unit = unit;
        inputs.push(inp);
        inp.addEventListener("input", () => {
          const vals = inputs.map((x) => x.value.trim());
          if (nullable && vals.every((v) => v === "")) delete parent[key];
          else parent[key] = vals.map((v) => conv.store(parseValue(v)));
          this.onChange();
        });
        tuple.appendChild(inp);
      }
      row.appendChild(tuple);
      return row;
    }
    if (s.enum) {
      const sel = document.createElement("select");
      sel.dataset.path = path.join(".");
      for (const opt of s.enum) sel.add(new Option(String(opt), String(opt)));
      sel.value = String(parent[key] ?? s.enum[0]);
      sel.addEventListener("change", () => { parent[key] = sel.value; this.onChange(); });
      row.appendChild(sel);
      return row;
    }
    if (s.type === "boolean") {
      const box = document.createElement("input");
      box.type = "checkbox";
      box.dataset.path = path.join(".");
      box.checked = Boolean(parent[key]);
      box.addEventListener("change", () => { parent[key] = box.checked; this.onChange(); });
      row.appendChild(box);
      return row;
    }
    const isNumber = s.type === "number" || s.type === "integer";
    const inp = this.input(isNumber ? conv.show(parent[key] ?? "") : parent[key] ?? "");
    inp.dataset.path = path.join(".");
    if (isNumber) inp.dataset.number = "1";
    if (unit) inp.dataset.unit = unit;
    const used = (outer ?? raw)["x-used-default"];
    if (used) inp.placeholder = `${used} (used if empty)`;
    inp.addEventListener("input", () => {
      const text = inp.value.trim();
      if (text === "" && nullable) delete parent[key];
      else parent[key] = isNumber ? conv.store(parseValue(text)) : inp.value;
      this.onChange();
    });
    row.appendChild(inp);
    return row;
  }

  private input(v: Json): HTMLInputElement {
    const inp = document.createElement("input");
    inp.value = v === null || v === undefined ? "" : String(v);
    inp.spellcheck = false;
    return inp;
  }
}

/** How a field's stored value is shown and read back: as it is, or radians shown in degrees. */
interface Conversion { show(v: Json): Json; store(v: number | string): number | string }
const SAME: Conversion = { show: (v) => v, store: (v) => v };
const DEGREES: Conversion = {
  // 12 significant digits: 0.3490658503988659 rad shows as 20, not 19.999999999999996
  show: (v) => (typeof v === "number" ? Number((v * 180 / Math.PI).toPrecision(12)) : v),
  store: (v) => (typeof v === "number" ? v * Math.PI / 180 : v),
};

/** pydantic's message without its "Value error, " prefix. */
export function cleanMessage(msg: string): string {
  return msg.replace(/^Value error, /, "");
}

/** Mark a field invalid and put its message in ``container`` (beside the field). */
export function markInvalid(el: Element, container: Element, msg: string): void {
  el.classList.add("invalid");
  const span = document.createElement("span");
  span.className = "field-error";
  span.textContent = msg;
  container.appendChild(span);
}

/** A number when the text is one; the text itself otherwise (so the library names the error). */
export function parseValue(text: string): number | string {
  const t = text.trim();
  if (t !== "" && /^[-+]?(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$/.test(t)) return Number(t);
  return text;
}

/** A field's label as the page shows it (its label's text, the field itself left out), or
 * its path in the file where it has none. */
export function labelOf(el: Element): string {
  const label = el.closest("label");
  if (label) {
    const copy = label.cloneNode(true) as HTMLElement;
    copy.querySelectorAll("input, select, textarea, .field-error").forEach((c) => c.remove());
    const text = copy.textContent?.replace(/\s+/g, " ").trim();
    if (text) return text;
  }
  return (el as HTMLElement).dataset.path ?? el.getAttribute("aria-label") ?? "a field";
}

/** Say in ``box`` which fields were refused: ``intro``, then each field's label a link that
 * opens its section, scrolls it into view and focuses it, then ``rest`` (errors of no field). */
export function linkFields(box: HTMLElement, intro: string, fields: Element[], rest: string[] = []): void {
  box.replaceChildren(document.createTextNode(intro));
  fields.forEach((el, k) => {
    const a = document.createElement("a");
    a.textContent = labelOf(el);
    a.dataset.field = (el as HTMLElement).dataset.path ?? (el as HTMLElement).dataset.run ?? "";
    a.addEventListener("click", () => {
      // open every closed section around it (a link of the advanced section sits two deep)
      for (let f = el.closest("fieldset.collapsed"); f; f = f.parentElement?.closest("fieldset.collapsed") ?? null) {
        f.classList.remove("collapsed");
      }
      el.scrollIntoView({ block: "center" });
      (el as HTMLInputElement).focus();
    });
    box.append(a, document.createTextNode(k < fields.length - 1 ? ", " : "."));
  });
  if (rest.length) box.append(document.createTextNode(` ${rest.join(" ")}`));
}
