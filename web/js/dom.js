// Small DOM and formatting helpers shared by the dashboard modules.

export const $ = (id) => document.getElementById(id);

/** Create an element: el("div", {class: "x", dataset: {a: 1}}, child, "text"). */
export function el(tag, attrs = {}, ...children) {
  const node = document.createElement(tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (v === undefined || v === null || v === false) continue;
    if (k === "class") node.className = v;
    else if (k === "dataset") Object.assign(node.dataset, v);
    else if (k === "text") node.textContent = v;
    else if (k.startsWith("on") && typeof v === "function") node.addEventListener(k.slice(2), v);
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

/** Create an SVG element with attributes. */
export function svg(tag, attrs = {}, ...children) {
  const node = document.createElementNS(SVG_NS, tag);
  for (const [k, v] of Object.entries(attrs)) {
    if (v === undefined || v === null) continue;
    if (k === "text") node.textContent = v;
    else node.setAttribute(k, String(v));
  }
  for (const c of children.flat()) if (c) node.append(c);
  return node;
}

export function fmt(x, digits = 2, unit = "") {
  if (x === null || x === undefined || !Number.isFinite(x)) return "—";
  return x.toFixed(digits) + (unit ? unit : "");
}

/** Heading in degrees to [0, 360). */
export function wrap360(deg) {
  return ((deg % 360) + 360) % 360;
}

/** Angle in degrees to (-180, 180]. */
export function wrap180(deg) {
  const w = wrap360(deg);
  return w > 180 ? w - 360 : w;
}

export const clamp = (x, lo, hi) => Math.min(hi, Math.max(lo, x));

/** Parse a typed number; "" and junk give NaN. */
export function parseNum(text) {
  if (typeof text === "number") return text;
  const s = String(text).trim();
  if (s === "") return NaN;
  return Number(s);
}

/** Resize a canvas's backing store to its CSS size times the device pixel ratio. */
export function fitCanvas(canvas) {
  const dpr = window.devicePixelRatio || 1;
  const w = Math.max(1, Math.round(canvas.clientWidth * dpr));
  const h = Math.max(1, Math.round(canvas.clientHeight * dpr));
  if (canvas.width !== w || canvas.height !== h) {
    canvas.width = w;
    canvas.height = h;
  }
  const ctx = canvas.getContext("2d");
  ctx.setTransform(dpr, 0, 0, dpr, 0, 0);
  return { ctx, w: canvas.clientWidth, h: canvas.clientHeight };
}

/** Show a transient message in an element (class ok|err), cleared after ms. */
export function flash(node, text, kind = "ok", ms = 4000) {
  node.textContent = text;
  node.dataset.kind = kind;
  clearTimeout(node._flashTimer);
  if (ms > 0) node._flashTimer = setTimeout(() => { node.textContent = ""; delete node.dataset.kind; }, ms);
}

export const css = (name) => getComputedStyle(document.documentElement).getPropertyValue(name).trim();

let toastTimer = 0;
/** The page's transient message (#toast), hidden again after ms. */
export function toast(text, kind = "ok", ms = 5000) {
  const t = document.getElementById("toast");
  if (!t) return;
  t.textContent = text;
  t.dataset.kind = kind;
  t.hidden = false;
  clearTimeout(toastTimer);
  toastTimer = setTimeout(() => { t.hidden = true; }, ms);
}
