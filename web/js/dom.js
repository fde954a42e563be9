// @ts-check
// Small DOM and formatting helpers shared by the dashboard modules.

/**
 * The page's element with this id. Typed as present: every id the modules look up is in
 * index.html or dives.html (or built by a module before it is looked up), and a missing one
 * fails at its first use as before. Where a lookup may miss, callers test the result.
 * @param {string} id
 * @returns {HTMLElement}
 */
export const $ = (id) => /** @type {HTMLElement} */ (document.getElementById(id));

/**
 * Set a node's text only when it differs. Assigning textContent replaces the text node even
 * with the same string, and every replacement costs the page a layout and a paint: the
 * instruments, the status bar and the input indicator are written many times a second, mostly
 * with what they already show.
 * @param {Node} node
 * @param {string} text
 */
export function setText(node, text) {
  if (node.textContent !== text) node.textContent = text;
}

/**
 * Set an element's attribute (a `data-` one as `dataset`, or the title) only when it differs,
 * for the same reason as {@link setText}.
 * @param {HTMLElement} node
 * @param {string} name an attribute name, e.g. "title" or "data-state"
 * @param {string} value
 */
export function setAttr(node, name, value) {
  if (node.getAttribute(name) !== value) node.setAttribute(name, value);
}

/**
 * Load a module's own stylesheet (css/...), for the modules that add parts to the page.
 * @param {string} href
 */
export function addStylesheet(href) {
  const link = document.createElement("link");
  link.rel = "stylesheet";
  link.href = href;
  document.head.append(link);
}

/**
 * Attributes of el(): `class`, `dataset` (an object), `text`, `on<event>` handlers, and any
 * attribute (true = present, false/null/undefined = left out, anything else as a string).
 * @typedef {{[name: string]: unknown}} ElAttrs
 */
/** @typedef {Node | string | number | boolean | null | undefined} ElChild */

/**
 * Create an element: el("div", {class: "x", dataset: {a: 1}}, child, "text").
 * @template {keyof HTMLElementTagNameMap} K
 * @param {K} tag
 * @param {ElAttrs} [attrs]
 * @param {...(ElChild | ElChild[])} children
 * @returns {HTMLElementTagNameMap[K]}
 */
export function el(tag, attrs = {}, ...children) {
  const node = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (v === undefined || v === null || v === false) continue;
    if (k === "class") node.className = /** @type {string} */ (v);
    else if (k === "dataset") Object.assign(node.dataset, v);
    else if (k === "text") node.textContent = /** @type {string} */ (v);
    else if (k.startsWith("on") && typeof v === "function") node.addEventListener(k.slice(2), /** @type {EventListener} */ (v));
    else if (v === true) node.setAttribute(k, "");
    else node.setAttribute(k, String(v));
  }
  for (const c of children.flat()) {
    if (c === null || c === undefined || c === false) continue;
    node.append(c instanceof Node ? c : document.createTextNode(String(c)));
  }
  return node;
}

const SVG_NS = "http://www.w3.org/2000/svg";

/**
 * Create an SVG element with attributes.
 * @template {keyof SVGElementTagNameMap} K
 * @param {K} tag
 * @param {ElAttrs} [attrs]
 * @param {...(Node | null | undefined | false | "" | 0 | (Node | null | undefined | false)[])} children
 * @returns {SVGElementTagNameMap[K]}
 */
export function svg(tag, attrs = {}, ...children) {
  const node = document.createElementNS(SVG_NS, tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (v === undefined || v === null) continue;
    if (k === "text") node.textContent = /** @type {string} */ (v);
    else node.setAttribute(k, String(v));
  }
  for (const c of children.flat()) if (c) node.append(c);
  return /** @type {SVGElementTagNameMap[K]} */ (node);
}

/**
 * A number with `digits` decimals and a unit suffix; "—" when unknown.
 * @param {number | null | undefined} x
 * @param {number} [digits]
 * @param {string} [unit]
 */
export function fmt(x, digits = 2, unit = "") {
  if (x === null || x === undefined || !Number.isFinite(x)) return "—";
  return x.toFixed(digits) + (unit ? unit : "");
}

/**
 * Heading in degrees to [0, 360).
 * @param {number} deg
 */
export function wrap360(deg) {
  return ((deg % 360) + 360) % 360;
}

/**
 * Angle in degrees to (-180, 180].
 * @param {number} deg
 */
export function wrap180(deg) {
  const w = wrap360(deg);
  return w > 180 ? w - 360 : w;
}

/** @type {(x: number, lo: number, hi: number) => number} */
export const clamp = (x, lo, hi) => Math.min(hi, Math.max(lo, x));

/**
 * Parse a typed number; "" and junk give NaN.
 * @param {unknown} text
 */
export function parseNum(text) {
  if (typeof text === "number") return text;
  const s = String(text).trim();
  if (s === "") return NaN;
  return Number(s);
}

/**
 * Resize a canvas's backing store to its CSS size times the device pixel ratio.
 * @param {HTMLCanvasElement} canvas
 */
export function fitCanvas(canvas) {
  const dpr = window.devicePixelRatio || 1;
  const w = Math.max(1, Math.round(canvas.clientWidth * dpr));
  const h = Math.max(1, Math.round(canvas.clientHeight * dpr));
  if (canvas.width !== w || canvas.height !== h) {
    canvas.width = w;
    canvas.height = h;
  }
  // a 2d context is always had for a canvas that has none of another kind
  const ctx = /** @type {CanvasRenderingContext2D} */ (canvas.getContext("2d"));
  ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
  return { ctx, w: canvas.clientWidth, h: canvas.clientHeight };
}

/** How a message is styled (css: [data-kind="ok"], [data-kind="err"]). */
/** @typedef {"ok" | "err"} MessageKind */

/** @type {WeakMap<HTMLElement, ReturnType<typeof setTimeout>>} */
const flashTimers = new WeakMap();

/**
 * Show a transient message in an element (class ok|err), cleared after ms.
 * @param {HTMLElement} node
 * @param {string} text
 * @param {MessageKind} [kind]
 * @param {number} [ms]
 */
export function flash(node, text, kind = "ok", ms = 4000) {
  node.textContent = text;
  node.dataset.kind = kind;
  clearTimeout(flashTimers.get(node));
  if (ms > 0) flashTimers.set(node, setTimeout(() => { node.textContent = ""; delete node.dataset.kind; }, ms));
}

/** @type {(name: string) => string} */
export const css = (name) => getComputedStyle(document.documentElement).getPropertyValue(name).trim();

/** @type {ReturnType<typeof setTimeout> | undefined} */
let toastTimer;
/**
 * The page's transient message (#toast), hidden again after ms.
 * @param {string} text
 * @param {MessageKind} [kind]
 * @param {number} [ms]
 */
export function toast(text, kind = "ok", ms = 5000) {
  const t = document.getElementById("toast");
  if (!t) return;
  t.textContent = text;
  t.dataset.kind = kind;
  t.hidden = false;
  clearTimeout(toastTimer);
  toastTimer = setTimeout(() => { t.hidden = true; }, ms);
}
