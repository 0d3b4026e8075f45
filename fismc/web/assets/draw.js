// The classroom page's drawing (app.js draws with it): canvases sized for the screen, a
// 2-D context that writes SVG from the same calls, plots against time, labels placed so
// that they do not overlap. No library.
window.FISMC_DRAW = (() => {
  "use strict";

  // --- drawing surfaces: a canvas, or an SVG drawn by the same code ------------------
  function sized(canvas) {
    const ratio = window.devicePixelRatio || 1;
    const width = Math.max(canvas.clientWidth, 200);
    const height = Math.max(canvas.clientHeight, 120);
    canvas.width = Math.round(width * ratio);
    canvas.height = Math.round(height * ratio);
    const ctx = canvas.getContext("2d");
    ctx.setTransform(ratio, 0, 0, ratio, 0, 0);
    ctx.clearRect(0, 0, width, height);
    return { ctx, width, height, canvas };
  }

  const measurer = document.createElement("canvas").getContext("2d");
  const xml = (text) => String(text).replace(/[&<>"]/g, (c) => ({ "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;" })[c]);
  const STYLE = ["strokeStyle", "fillStyle", "lineWidth", "font", "textAlign", "textBaseline", "lineCap", "globalAlpha"];

  // The part of CanvasRenderingContext2D the page draws with, writing SVG: a plot saved
  // as SVG is the plot on the screen, in vectors.
  class SvgContext {
    constructor(width, height) {
      Object.assign(this, { strokeStyle: "#000", fillStyle: "#000", lineWidth: 1, font: "10px sans-serif",
        textAlign: "start", textBaseline: "alphabetic", lineCap: "butt", globalAlpha: 1 });
      Object.assign(this, { width, height, body: [], defs: [], stack: [], m: [1, 0, 0, 1, 0, 0], dash: [], d: [], groups: 0 });
    }
    save() {
      this.stack.push({ style: STYLE.map((k) => this[k]), m: this.m.slice(), dash: this.dash, groups: this.groups });
      this.groups = 0;
    }
    restore() {
      const saved = this.stack.pop();
      this.body.push("</g>".repeat(this.groups));
      STYLE.forEach((k, i) => { this[k] = saved.style[i]; });
      Object.assign(this, { m: saved.m, dash: saved.dash, groups: saved.groups });
    }
    setTransform(...m) { this.m = m; }
    translate(x, y) { const m = this.m; m[4] += m[0] * x + m[2] * y; m[5] += m[1] * x + m[3] * y; }
    rotate(a) {
      const [p, q, r, s, e, f] = this.m, c = Math.cos(a), n = Math.sin(a);
      this.m = [p * c + r * n, q * c + s * n, r * c - p * n, s * c - q * n, e, f];
    }
    point(x, y) {
      const m = this.m;
      return `${+(m[0] * x + m[2] * y + m[4]).toFixed(2)} ${+(m[1] * x + m[3] * y + m[5]).toFixed(2)}`;
    }
    clearRect() {}
    setLineDash(dash) { this.dash = dash.slice(); }
    beginPath() { this.d = []; }
    moveTo(x, y) { this.d.push(`M${this.point(x, y)}`); }
    lineTo(x, y) { this.d.push(`L${this.point(x, y)}`); }
    rect(x, y, w, h) { this.moveTo(x, y); this.lineTo(x + w, y); this.lineTo(x + w, y + h); this.lineTo(x, y + h); this.d.push("Z"); }
    arc(x, y, r) {  // a whole circle, the only arc the page draws, in two halves
      this.moveTo(x + r, y);
      this.d.push(`A${r} ${r} 0 1 1 ${this.point(x - r, y)}`, `A${r} ${r} 0 1 1 ${this.point(x + r, y)}`);
    }
    opacity() { return this.globalAlpha < 1 ? ` opacity="${this.globalAlpha}"` : ""; }
    stroke() {
      const dash = this.dash.length ? ` stroke-dasharray="${this.dash.join(" ")}"` : "";
      this.body.push(`<path d="${this.d.join("")}" fill="none" stroke="${this.strokeStyle}" ` +
        `stroke-width="${this.lineWidth}" stroke-linecap="${this.lineCap}"${dash}${this.opacity()}/>`);
    }
    fill() { this.body.push(`<path d="${this.d.join("")}" fill="${this.fillStyle}"${this.opacity()}/>`); }
    clip() {
      const id = `clip${this.defs.length}`;
      this.defs.push(`<clipPath id="${id}"><path d="${this.d.join("")}"/></clipPath>`);
      this.body.push(`<g clip-path="url(#${id})">`);
      this.groups++;
    }
    measureText(text) { measurer.font = this.font; return measurer.measureText(text); }
    fillText(text, x, y) {
      const anchor = { left: "start", start: "start", center: "middle", right: "end", end: "end" }[this.textAlign];
      const baseline = { top: "hanging", middle: "central", bottom: "text-after-edge" }[this.textBaseline] || "alphabetic";
      this.body.push(`<text transform="matrix(${this.m.map((v) => +v.toFixed(4)).join(" ")})" x="${x}" y="${y}" ` +
        `text-anchor="${anchor}" dominant-baseline="${baseline}" fill="${this.fillStyle}" ` +
        `style="font: ${this.font}"${this.opacity()}>${xml(text)}</text>`);
    }
    svg() {
      return `<svg xmlns="http://www.w3.org/2000/svg" width="${this.width}" height="${this.height}" ` +
        `viewBox="0 0 ${this.width} ${this.height}"><defs>${this.defs.join("")}</defs>` +
        `<rect width="100%" height="100%" fill="#fff"/>${this.body.join("")}${"</g>".repeat(this.groups)}</svg>`;
    }
  }

  // --- plots --------------------------------------------------------------------------
  function niceTicks(lo, hi, count) {
    const raw = (hi - lo) / count;
    const base = 10 ** Math.floor(Math.log10(raw));
    const step = [1, 2, 5, 10].map((f) => f * base).find((s) => s >= raw) || raw;
    const ticks = [];
    for (let v = Math.ceil(lo / step) * step; v <= hi + step * 1e-9; v += step) {
      ticks.push(Math.abs(v) < step * 1e-9 ? 0 : v);
    }
    return ticks;
  }

  function label(v) {
    return Math.abs(v) >= 1e4 || (Math.abs(v) < 1e-3 && v !== 0) ? v.toExponential(0) : `${+v.toPrecision(4)}`;
  }

  // Lines against time over the window [t0, t1]: lines = [{y, colour, name, dash, faint}]
  // (y[k] at t = k period, s; a faint line is the compared run's, named once in the legend
  // by `compared`), on a log axis if `log`. Keeps the plot's frame on the surface's
  // canvas, for the pointer's zoom and pan.
  function plot(surface, lines, { ylabel, period, log = false, window: [t0, t1], compared = "" }) {
    const { ctx, width, height } = surface;
    const first = Math.max(0, Math.floor(t0 / period)), last = Math.ceil(t1 / period);
    let lo = Infinity, hi = -Infinity;
    for (const line of lines) {
      for (let k = first; k <= Math.min(last, line.y.length - 1); k++) {
        const v = line.y[k];
        if (!Number.isFinite(v) || (log && v <= 0)) continue;
        lo = Math.min(lo, v);
        hi = Math.max(hi, v);
      }
    }
    if (!(lo <= hi)) { lo = log ? 1e-6 : -1; hi = 1; }
    if (log) { lo = Math.log10(lo); hi = Math.log10(hi); lo = Math.max(lo, hi - 8); }
    if (hi - lo < 1e-12) { lo -= 1; hi += 1; }
    const pad = 0.05 * (hi - lo);
    lo -= pad; hi += pad;
    ctx.font = "12px system-ui, sans-serif";
    const yticks = log ? niceTicks(Math.ceil(lo), Math.floor(hi), 6).filter(Number.isInteger) : niceTicks(lo, hi, 5);
    const ytext = yticks.map((v) => (log ? `1e${v}` : label(v)));
    // the tick labels' widest sets the margin, so the axis' name never runs into them
    const left = 30 + Math.max(...ytext.map((t) => ctx.measureText(t).width), 0), right = 12, top = 12, bottom = 36;
    const w = width - left - right, h = height - top - bottom;
    if (surface.canvas) surface.canvas.frame = { left, w, t0, t1 };
    const X = (t) => left + (w * (t - t0)) / (t1 - t0);
    const Y = (v) => top + h * (1 - ((log ? Math.log10(Math.max(v, 1e-300)) : v) - lo) / (hi - lo));
    ctx.strokeStyle = "#ddd";
    ctx.fillStyle = "#444";
    ctx.lineWidth = 1;
    ctx.textAlign = "right";
    ctx.textBaseline = "middle";
    yticks.forEach((v, i) => {
      const y = log ? top + h * (1 - (v - lo) / (hi - lo)) : Y(v);
      ctx.beginPath(); ctx.moveTo(left, y); ctx.lineTo(left + w, y); ctx.stroke();
      ctx.fillText(ytext[i], left - 6, y);
    });
    ctx.textAlign = "center";
    ctx.textBaseline = "top";
    for (const t of niceTicks(t0, t1, 6)) {
      ctx.beginPath(); ctx.moveTo(X(t), top); ctx.lineTo(X(t), top + h); ctx.stroke();
      ctx.fillText(label(t), X(t), top + h + 4);
    }
    ctx.fillText("time (s)", left + w / 2, top + h + 20);
    ctx.save();
    ctx.translate(14, top + h / 2);
    ctx.rotate(-Math.PI / 2);
    ctx.fillText(ylabel, 0, -8);
    ctx.restore();
    ctx.save();
    ctx.beginPath(); ctx.rect(left, top, w, h); ctx.clip();
    for (const line of [...lines.filter((l) => l.faint), ...lines.filter((l) => !l.faint)]) {
      ctx.strokeStyle = line.colour;
      ctx.lineWidth = line.faint ? 1 : 1.5;
      ctx.globalAlpha = line.faint ? 0.4 : 1;
      ctx.setLineDash(line.dash || []);
      ctx.beginPath();
      let drawing = false;
      for (let k = Math.max(first - 1, 0); k <= Math.min(last + 1, line.y.length - 1); k++) {
        const v = line.y[k];
        if (!Number.isFinite(v) || (log && v <= 0)) { drawing = false; continue; }
        if (drawing) ctx.lineTo(X(k * period), Y(v)); else ctx.moveTo(X(k * period), Y(v));
        drawing = true;
      }
      ctx.stroke();
    }
    ctx.restore();
    ctx.textAlign = "left";
    ctx.textBaseline = "middle";
    const legend = lines.filter((l) => !l.faint);
    if (compared) legend.push({ colour: "#888", name: compared, faint: true });
    let x = left + 8, y = top + 10;
    for (const line of legend) {
      const wide = 30 + ctx.measureText(line.name).width;
      if (x > left + 8 && x + wide > left + w) { x = left + 8; y += 16; }  // a narrow screen
      ctx.strokeStyle = line.colour;
      ctx.lineWidth = line.faint ? 1 : 1.5;
      ctx.globalAlpha = line.faint ? 0.6 : 1;
      ctx.setLineDash(line.dash || []);
      ctx.beginPath(); ctx.moveTo(x, y); ctx.lineTo(x + 18, y); ctx.stroke();
      ctx.globalAlpha = 1;
      ctx.fillStyle = "#222";
      ctx.fillText(line.name, x + 22, y);
      x += wide;
    }
    ctx.setLineDash([]);
  }

  // Labels where they overlap no label drawn before: each tries the places around its
  // point in turn, then the same places farther out. Returns the boxes, [x, y, w, h].
  function placeLabels(ctx, labels) {
    const boxes = [];
    const clear = (b) => boxes.every((o) => b[0] + b[2] + 1 < o[0] || o[0] + o[2] + 1 < b[0] ||
      b[1] + b[3] + 1 < o[1] || o[1] + o[3] + 1 < b[1]);
    ctx.textAlign = "left";
    ctx.textBaseline = "middle";
    for (const { text, x, y, colour } of labels) {
      const w = ctx.measureText(text).width, h = 14;
      const around = [[4, 0], [4, -h], [4, h], [-w - 4, 0], [-w / 2, -h], [-w / 2, h], [-w - 4, -h], [-w - 4, h]];
      let box = null;
      for (let far = 1; far <= 6 && !box; far++) {
        for (const [dx, dy] of around) {
          const b = [x + far * dx, y + far * dy - h / 2, w, h];
          if (clear(b)) { box = b; break; }
        }
      }
      box = box || [x + 4, y - h / 2, w, h];
      boxes.push(box);
      ctx.fillStyle = colour;
      ctx.fillText(text, box[0], box[1] + h / 2);
    }
    return boxes;
  }

  return { sized, SvgContext, plot, placeLabels };
})();
