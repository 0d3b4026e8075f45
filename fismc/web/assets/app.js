// The fismc classroom page: runs a scenario's WebAssembly module (site.js says what each
// holds, models/<key>.js carry them), shows Table 3 beside the paper's row, the errors,
// the disturbance against its estimate and the arm in 3-D. No library, no network.
(() => {
  "use strict";
  const SITE = window.FISMC_SITE;
  const WASM = window.FISMC_WASM || {};
  const $ = (id) => document.getElementById(id);
  const scenarios = Object.fromEntries(SITE.scenarios.map((s) => [s.key, s]));
  const COLOURS = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b"];
  const ENOSYS = 52; // a WASI call the module makes (none is expected) is refused
  const modules = {};
  let values = {};
  let result = null;
  let running = false;
  let pending = false;

  // --- the WebAssembly modules ------------------------------------------------------
  function decode(text) {
    const raw = atob(text);
    const bytes = new Uint8Array(raw.length);
    for (let i = 0; i < raw.length; i++) bytes[i] = raw.charCodeAt(i);
    return bytes;
  }

  function load(key) {
    key = scenarios[key].module;
    if (!modules[key]) {
      modules[key] = (async () => {
        const module = await WebAssembly.compile(decode(WASM[key]));
        const imports = {};
        for (const wanted of WebAssembly.Module.imports(module)) {
          imports[wanted.module] = imports[wanted.module] || {};
          imports[wanted.module][wanted.name] = () => ENOSYS;
        }
        const instance = await WebAssembly.instantiate(module, imports);
        if (instance.exports._initialize) instance.exports._initialize();
        return instance.exports;
      })();
    }
    return modules[key];
  }

  function cString(exports, pointer) {
    const memory = new Uint8Array(exports.memory.buffer);
    let end = pointer;
    while (memory[end]) end++;
    return new TextDecoder().decode(memory.subarray(pointer, end));
  }

  // The arguments of `simulate`, checked as the Python API checks them (the ranges are the
  // laws' own, from site.js: fismc.model.ranges), before anything runs.
  function check(key, settings, T) {
    const scenario = scenarios[key];
    if (scenario === undefined) {
      throw new Error(`scenario must be one of ${SITE.scenarios.map((s) => s.key).join(", ")}, ` +
        `got ${JSON.stringify(key)}`);
    }
    if (typeof T !== "number" || !Number.isFinite(T) || T <= 0) {
      throw new Error(`T must be a finite time > 0 in s, got ${JSON.stringify(T)}`);
    }
    const bytes = (Math.floor(T / SITE.period + 1e-9) + 1) * scenario.ny * 8;
    if (bytes > SITE.max_bytes) {
      const longest = Math.floor(SITE.max_bytes / (8 * scenario.ny)) * SITE.period;
      throw new Error(`T = ${T} s would keep ${(bytes / 2 ** 20).toFixed(0)} MiB of samples; ` +
        `the page keeps at most ${SITE.max_bytes / 2 ** 20} MiB: T up to ${longest.toFixed(0)} s`);
    }
    if (settings === null || typeof settings !== "object" || Array.isArray(settings)) {
      throw new Error(`settings must be an object of parameter values, got ${JSON.stringify(settings)}`);
    }
    for (const [name, value] of Object.entries(settings)) {
      const param = scenario.params[name];
      if (param === undefined) {
        throw new Error(`scenario ${key} has no parameter ${JSON.stringify(name)}; its ` +
          `parameters are ${Object.keys(scenario.params).sort().join(", ")}`);
      }
      if (typeof value !== "number" || !Number.isFinite(value)) {
        throw new Error(`${name} must be a finite number, got ${JSON.stringify(value)}`);
      }
      const [low, high, lowOpen, highOpen] = param.bounds;
      const above = low === null || (lowOpen ? value > low : value >= low);
      const below = high === null || (highOpen ? value < high : value <= high);
      if (!above || !below) throw new Error(`${name} must be ${param.allowed}, got ${value}`);
    }
    return scenario;
  }

  // One run from t = 0 to T: every output at t = 0, period, ..., T (fismc/web/c/web.c).
  async function simulate(key, settings, T) {
    const scenario = check(key, settings, T);
    const e = await load(key);
    if (e.fismc_web_new() !== 0) throw new Error("the model has no memory left");
    for (const [name, value] of Object.entries(settings)) {
      const param = scenario.params[name];
      if (param) for (const vr of param.vrs) e.fismc_web_set(vr, value);
    }
    const start = performance.now();
    const rows = e.fismc_web_run(T, SITE.period);
    const seconds = (performance.now() - start) / 1000;
    if (rows < 0) throw new Error("the model has no memory left");
    const ny = e.fismc_web_ny();
    const data = new Float64Array(e.memory.buffer, e.fismc_web_samples(), rows * ny).slice();
    const expected = Math.floor(T / SITE.period + 1e-9) + 1;
    const message = rows < expected ? cString(e, e.fismc_web_message()) : "";
    return { key, scenario, T, rows, ny, data, seconds, message, settings: { ...settings } };
  }

  // The samples of output `label` (e.g. "p[0]"), one per row.
  function series(run, label) {
    const column = run.scenario.outputs[label];
    if (column === undefined) return null;
    const out = new Float64Array(run.rows);
    for (let k = 0; k < run.rows; k++) out[k] = run.data[k * run.ny + column];
    return out;
  }

  function signal(run, name, n) {
    const rows = [];
    for (let i = 0; i < n; i++) rows.push(series(run, `${name}[${i}]`));
    return rows;
  }

  // Eq. (19) over the samples t = 0, ..., T - period (fismc.analysis.metrics.table3_metrics).
  function table3(run) {
    const n = Math.floor(run.T / SITE.period + 1e-9);
    if (run.rows < n + 1 || n < 1) return null;
    const p = signal(run, "p", 3);
    const pd = signal(run, "p_d", 3);
    const E = [0, 1, 2].map((i) => {
      let sum = 0;
      for (let k = 0; k < n; k++) sum += (p[i][k] - pd[i][k]) ** 2;
      return Math.sqrt(sum / n);
    });
    let E_d = null;
    if (run.scenario.observer) {
      const d = signal(run, "d", SITE.arm.m);
      const dhat = signal(run, "d_hat", SITE.arm.m);
      let sum = 0;
      for (let k = 0; k < n; k++) for (let j = 0; j < SITE.arm.m; j++) sum += (dhat[j][k] - d[j][k]) ** 2;
      E_d = Math.sqrt(sum / n);
    }
    const E_t = Math.sqrt(E[0] ** 2 + E[1] ** 2 + E[2] ** 2);
    return { E_x: E[0], E_y: E[1], E_z: E[2], E_t, E_d };
  }

  // --- plots --------------------------------------------------------------------------
  function sized(canvas) {
    const ratio = window.devicePixelRatio || 1;
    const width = Math.max(canvas.clientWidth, 200);
    const height = Math.max(canvas.clientHeight, 120);
    canvas.width = Math.round(width * ratio);
    canvas.height = Math.round(height * ratio);
    const ctx = canvas.getContext("2d");
    ctx.setTransform(ratio, 0, 0, ratio, 0, 0);
    ctx.clearRect(0, 0, width, height);
    return { ctx, width, height };
  }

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

  // Lines against time: lines = [{y, colour, name, dash}], on a log axis if `log`.
  function plot(canvas, time, lines, { ylabel, log = false, T }) {
    const { ctx, width, height } = sized(canvas);
    const left = 64, right = 12, top = 12, bottom = 36;
    const w = width - left - right, h = height - top - bottom;
    let lo = Infinity, hi = -Infinity;
    for (const line of lines) {
      for (const v of line.y) {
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
    const X = (t) => left + (w * t) / T;
    const Y = (v) => top + h * (1 - ((log ? Math.log10(Math.max(v, 1e-300)) : v) - lo) / (hi - lo));
    ctx.font = "12px system-ui, sans-serif";
    ctx.strokeStyle = "#ddd";
    ctx.fillStyle = "#444";
    ctx.lineWidth = 1;
    const yticks = log ? niceTicks(Math.ceil(lo), Math.floor(hi), 6).filter(Number.isInteger) : niceTicks(lo, hi, 5);
    ctx.textAlign = "right";
    ctx.textBaseline = "middle";
    for (const v of yticks) {
      const y = log ? top + h * (1 - (v - lo) / (hi - lo)) : Y(v);
      ctx.beginPath(); ctx.moveTo(left, y); ctx.lineTo(left + w, y); ctx.stroke();
      ctx.fillText(log ? `1e${v}` : label(v), left - 6, y);
    }
    ctx.textAlign = "center";
    ctx.textBaseline = "top";
    for (const t of niceTicks(0, T, 6)) {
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
    for (const line of lines) {
      ctx.strokeStyle = line.colour;
      ctx.lineWidth = 1.5;
      ctx.setLineDash(line.dash || []);
      ctx.beginPath();
      let drawing = false;
      for (let k = 0; k < line.y.length; k++) {
        const v = line.y[k];
        if (!Number.isFinite(v) || (log && v <= 0)) { drawing = false; continue; }
        if (drawing) ctx.lineTo(X(time[k]), Y(v)); else ctx.moveTo(X(time[k]), Y(v));
        drawing = true;
      }
      ctx.stroke();
    }
    ctx.restore();
    ctx.setLineDash([]);
    ctx.textAlign = "left";
    ctx.textBaseline = "middle";
    let x = left + 8;
    for (const line of lines) {
      ctx.strokeStyle = line.colour;
      ctx.setLineDash(line.dash || []);
      ctx.beginPath(); ctx.moveTo(x, top + 10); ctx.lineTo(x + 18, top + 10); ctx.stroke();
      ctx.fillStyle = "#222";
      ctx.fillText(line.name, x + 22, top + 10);
      x += 30 + ctx.measureText(line.name).width;
    }
    ctx.setLineDash([]);
  }

  // --- the arm in 3-D (fismc.model.kinematics.frame_step, modified D-H) ----------------
  function mul(A, B) {
    const C = [[0, 0, 0], [0, 0, 0], [0, 0, 0]];
    for (let i = 0; i < 3; i++) for (let j = 0; j < 3; j++) for (let k = 0; k < 3; k++) C[i][j] += A[i][k] * B[k][j];
    return C;
  }

  function apply(R, v) {
    return [0, 1, 2].map((i) => R[i][0] * v[0] + R[i][1] * v[1] + R[i][2] * v[2]);
  }

  // Frames 1..m of the chain (fismc.manipulator.chain): each joint's fixed transform
  // (rotation row by row, then translation), then a turn about its z axis.
  function frames(theta) {
    const { origins } = SITE.arm;
    let R = [[1, 0, 0], [0, 1, 0], [0, 0, 1]];
    let o = [0, 0, 0];
    const Rs = [], os = [];
    for (let i = 0; i < theta.length; i++) {
      const c = origins[i];
      const R0 = [[c[0], c[1], c[2]], [c[3], c[4], c[5]], [c[6], c[7], c[8]]];
      const ct = Math.cos(theta[i]), st = Math.sin(theta[i]);
      const local = R0.map((row) => [row[0] * ct + row[1] * st, row[1] * ct - row[0] * st, row[2]]);
      const step = apply(R, [c[9], c[10], c[11]]);
      o = [o[0] + step[0], o[1] + step[1], o[2] + step[2]];
      R = mul(R, local);
      Rs.push(R);
      os.push(o);
    }
    return { Rs, os };
  }

  // The tubes' end points at theta, as fismc.reproduction.animation.arm_segments gives them.
  function tubes(theta) {
    const { Rs, os } = frames(theta);
    const out = [[[0, 0, 0], os[0]]];
    for (const tube of SITE.arm.tubes) {
      const R = Rs[tube.link];
      const s = apply(R, tube.start), axis = apply(R, tube.axis);
      const start = [0, 1, 2].map((i) => os[tube.link][i] + s[i]);
      out.push([start, [0, 1, 2].map((i) => start[i] + tube.length * axis[i])]);
    }
    return out;
  }

  const view = { yaw: -0.9, pitch: 0.45, k: 0 };

  function drawArm() {
    const canvas = $("arm");
    const { ctx, width, height } = sized(canvas);
    if (!result || result.rows === 0) return;
    const k = Math.min(view.k, result.rows - 1);
    const theta = [0, 1, 2, 3, 4, 5].map((i) => series(result, `theta[${i}]`)[k]);
    const pd = signal(result, "p_d", 3), p = signal(result, "p", 3);
    const cy = Math.cos(view.yaw), sy = Math.sin(view.yaw), cp = Math.cos(view.pitch), sp = Math.sin(view.pitch);
    const camera = (v) => {
      const x = cy * v[0] - sy * v[1], y = sy * v[0] + cy * v[1];
      return [x, cp * v[2] - sp * y, sp * v[2] + cp * y]; // screen right, up, depth
    };
    const all = tubes(theta).flat();
    for (let j = 0; j < result.rows; j += 10) all.push([pd[0][j], pd[1][j], pd[2][j]]);
    const seen = all.map(camera);
    const xs = seen.map((v) => v[0]), ys = seen.map((v) => v[1]);
    const span = Math.max(Math.max(...xs) - Math.min(...xs), Math.max(...ys) - Math.min(...ys), 0.5);
    const scale = (0.8 * Math.min(width, height)) / span;
    const mx = (Math.max(...xs) + Math.min(...xs)) / 2, my = (Math.max(...ys) + Math.min(...ys)) / 2;
    const screen = (v) => { const c = camera(v); return [width / 2 + scale * (c[0] - mx), height / 2 - scale * (c[1] - my)]; };
    ctx.lineWidth = 1;
    for (const [axis, name] of [[[0.3, 0, 0], "x"], [[0, 0.3, 0], "y"], [[0, 0, 0.3], "z"]]) {
      const [x0, y0] = screen([0, 0, 0]), [x1, y1] = screen(axis);
      ctx.strokeStyle = "#999";
      ctx.beginPath(); ctx.moveTo(x0, y0); ctx.lineTo(x1, y1); ctx.stroke();
      ctx.fillStyle = "#777";
      ctx.fillText(name, x1 + 3, y1);
    }
    const path = (rows, upto, colour, dash) => {
      ctx.strokeStyle = colour;
      ctx.setLineDash(dash);
      ctx.beginPath();
      for (let j = 0; j <= upto; j++) {
        const [x, y] = screen([rows[0][j], rows[1][j], rows[2][j]]);
        if (j) ctx.lineTo(x, y); else ctx.moveTo(x, y);
      }
      ctx.stroke();
      ctx.setLineDash([]);
    };
    path(pd, result.rows - 1, "#aaa", [4, 4]);
    path(p, k, COLOURS[0], []);
    const ends = tubes(theta).map(([a, b]) => ({ a, b, depth: (camera(a)[2] + camera(b)[2]) / 2 }));
    ends.sort((u, v) => v.depth - u.depth);
    ctx.lineCap = "round";
    for (const { a, b } of ends) {
      const [x0, y0] = screen(a), [x1, y1] = screen(b);
      ctx.strokeStyle = "#555";
      ctx.lineWidth = 9;
      ctx.beginPath(); ctx.moveTo(x0, y0); ctx.lineTo(x1, y1); ctx.stroke();
      ctx.strokeStyle = "#bbb";
      ctx.lineWidth = 5;
      ctx.beginPath(); ctx.moveTo(x0, y0); ctx.lineTo(x1, y1); ctx.stroke();
    }
    const [tx, ty] = screen([pd[0][k], pd[1][k], pd[2][k]]);
    ctx.fillStyle = COLOURS[3];
    ctx.beginPath(); ctx.arc(tx, ty, 4, 0, 2 * Math.PI); ctx.fill();
    // the current, along x: an arrow from the base, as long as 10 s of its flow
    const u = "current" in values ? values.current : 0;
    if (u > 0) {
      const [x0, y0] = screen([0, 0, 0]), [x1, y1] = screen([10 * u, 0, 0]);
      const a = Math.atan2(y1 - y0, x1 - x0);
      ctx.strokeStyle = ctx.fillStyle = "#1f77b4";
      ctx.lineWidth = 2;
      ctx.beginPath(); ctx.moveTo(x0, y0); ctx.lineTo(x1, y1); ctx.stroke();
      ctx.beginPath(); ctx.moveTo(x1, y1);
      ctx.lineTo(x1 - 9 * Math.cos(a - 0.4), y1 - 9 * Math.sin(a - 0.4));
      ctx.lineTo(x1 - 9 * Math.cos(a + 0.4), y1 - 9 * Math.sin(a + 0.4)); ctx.fill();
      ctx.fillText(`current ${u} m/s`, x1 + 5, y1 + 12);
    }
    const t = (k * SITE.period).toFixed(1);
    $("clock").textContent = `t = ${t} s`;
    const at = (rows) => rows.map((r) => r[k].toFixed(3)).join(", ");
    const miss = Math.hypot(...[0, 1, 2].map((i) => p[i][k] - pd[i][k]));
    canvas.setAttribute("aria-label", `The arm at t = ${t} s: end effector at (${at(p)}) m, ` +
      `target at (${at(pd)}) m, ${(1000 * miss).toFixed(1)} mm apart` +
      (u > 0 ? `; current ${u} m/s along x` : "") + ". Arrow keys turn the view.");
  }

  // --- the page -----------------------------------------------------------------------
  function show(id, row) {
    for (const cell of $(id).querySelectorAll("td")) {
      const v = row ? row[cell.dataset.key] : null;
      cell.textContent = v === null || v === undefined ? "—" : v.toPrecision(3);
      cell.dataset.value = v === null || v === undefined ? "" : `${v}`;
    }
  }

  function drawPlots() {
    if (!result) return;
    const time = Float64Array.from({ length: result.rows }, (_, k) => k * SITE.period);
    const p = signal(result, "p", 3), pd = signal(result, "p_d", 3);
    const loge = $("loge").checked;
    const e = [0, 1, 2].map((i) => p[i].map((v, k) => 1000 * (loge ? Math.abs(v - pd[i][k]) : v - pd[i][k])));
    const names = ["x", "y", "z"].map((axis) => (loge ? `|e_${axis}|` : `e_${axis}`));
    plot($("errors"), time, names.map((name, i) => ({ y: e[i], colour: COLOURS[i], name })),
      { ylabel: "mm", log: loge, T: result.T });
    const j = +$("joint").value;
    const d = series(result, `d[${j}]`), dhat = series(result, `d_hat[${j}]`);
    const log = $("logd").checked;
    let lines;
    if (log && dhat) lines = [{ y: d.map((v, k) => Math.abs(v - dhat[k])), colour: COLOURS[3], name: `|d − d̂|, joint ${j + 1}` }];
    else {
      lines = [{ y: d, colour: "#222", name: `d, joint ${j + 1}` }];
      if (dhat) lines.push({ y: dhat, colour: COLOURS[1], name: "d̂ (observer)", dash: [6, 3] });
      else lines[0].name += " (no observer: d̂ = 0)";
    }
    plot($("disturbance"), time, lines, { ylabel: "rad/s²", log: log && !!dhat, T: result.T });
    const tau = series(result, `tau[${j}]`);
    plot($("torque"), time, [{ y: tau, colour: COLOURS[2], name: `τ, joint ${j + 1}` }],
      { ylabel: "N m", log: false, T: result.T });
    drawArm();
  }

  function settingsOf(key) {
    return Object.fromEntries(Object.entries(scenarios[key].params).map(([name, p]) => [name, p.value]));
  }

  function buildSliders() {
    const key = $("scenario").value;
    const box = $("sliders");
    box.textContent = "";
    for (const s of SITE.sliders) {
      if (!(s.name in scenarios[key].params)) continue;
      const div = document.createElement("div");
      div.className = "slider";
      const id = `slider-${s.name}`;
      div.innerHTML = `<label for="${id}"><span></span><output aria-hidden="true"></output></label>
        <input id="${id}" type="range" aria-describedby="q-${s.name}">
        <p class="question" id="q-${s.name}"></p>`;
      div.querySelector("span").textContent = s.label;
      div.querySelector(".question").textContent = `Predict, then try: ${s.question}`;
      const input = div.querySelector("input");
      const unit = s.unit === "1" ? "" : s.unit;
      const out = div.querySelector("output");
      // a log slider moves over the indices of its positions (site.py's Slider.positions)
      const at = s.positions ? (i) => s.positions[i] : (v) => v;
      if (s.positions) {
        const near = s.positions.reduce((best, p, i) =>
          Math.abs(p - values[s.name]) < Math.abs(s.positions[best] - values[s.name]) ? i : best, 0);
        Object.assign(input, { min: 0, max: s.positions.length - 1, step: 1, value: near });
      } else {
        Object.assign(input, { min: s.low, max: s.high, step: s.step, value: values[s.name] });
      }
      input.dataset.name = s.name;
      const shown = (v) => `${s.positions ? +v.toPrecision(3) : v} ${unit}`;
      out.textContent = shown(values[s.name]);
      input.setAttribute("aria-label", s.label);  // its name, then its value, apart
      input.setAttribute("aria-valuetext", shown(values[s.name]));
      input.addEventListener("input", () => {
        values[s.name] = at(+input.value);
        out.textContent = shown(values[s.name]);
        input.setAttribute("aria-valuetext", shown(values[s.name]));
        if ($("live").checked) schedule();
      });
      box.appendChild(div);
    }
  }

  // The run's settings in the page's link, "#scenario=5&T=60&Kp=12": a link a teacher
  // sends opens the same run. Only what differs from the scenario's own values is written.
  function linkOf(key, T) {
    const base = settingsOf(key);
    const parts = [`scenario=${key}`, `T=${T}`];
    for (const [name, v] of Object.entries(values)) if (v !== base[name]) parts.push(`${name}=${v}`);
    return "#" + parts.join("&");
  }

  function linked() {
    const link = new URLSearchParams(location.hash.slice(1));
    const key = link.get("scenario");
    const T = link.get("T");
    const settings = {};
    for (const [name, v] of link) if (name !== "scenario" && name !== "T") settings[name] = +v;
    return { key: key in scenarios ? key : null, T, settings };
  }

  function chooseScenario(settings = {}) {
    const key = $("scenario").value;
    values = settingsOf(key);
    for (const [name, v] of Object.entries(settings)) if (name in values) values[name] = v;
    $("title").textContent = scenarios[key].title;
    buildSliders();
    show("paper", scenarios[key].paper);
    schedule();
  }

  async function run() {
    running = true;
    const key = $("scenario").value;
    const T = +$("horizon").value;
    $("status").className = "";
    $("status").textContent = "Running...";
    try {
      result = await simulate(key, values, T);
      const row = table3(result);
      show("ours", row);
      const made = ((result.rows - 1) * SITE.period).toFixed(1);
      if (result.message) {
        $("status").className = "error";
        $("status").textContent = `The run stopped: ${result.message}. Shown: the ${made} s it made.`;
      } else {
        $("status").textContent = `${T} s simulated in ${result.seconds.toFixed(2)} s, in this page.` +
          (T === SITE.horizon ? "" : " Table 3 is the paper's over 300 s.");
      }
      history.replaceState(null, "", linkOf(key, T));
      $("time").max = Math.max(result.rows - 1, 0);
      view.k = Math.min(view.k, result.rows - 1);
      $("time").value = view.k;
      drawPlots();
    } catch (error) {
      $("status").className = "error";
      $("status").textContent = `${error.message}`;
    }
    running = false;
    document.body.dataset.runs = `${(+document.body.dataset.runs || 0) + 1}`;
    if (pending) { pending = false; schedule(); }
  }

  function schedule() {
    if (running) { pending = true; return; }
    setTimeout(run, 0);
  }

  function setup() {
    const select = $("scenario");
    const groups = { case: "The paper's cases", controller: "Each controller on case 5's plant and current" };
    for (const [group, title] of Object.entries(groups)) {
      const optgroup = document.createElement("optgroup");
      optgroup.label = title;
      for (const s of SITE.scenarios.filter((s) => s.group === group)) {
        optgroup.appendChild(new Option(s.label, s.key));
      }
      if (optgroup.children.length) select.appendChild(optgroup);
    }
    const link = linked();
    select.value = link.key || (scenarios["5"] ? "5" : SITE.scenarios[0].key);
    if ([...$("horizon").options].some((o) => o.value === link.T)) $("horizon").value = link.T;
    SITE.arm.joints.forEach((name, j) => $("joint").appendChild(new Option(`${j + 1}: ${name}`, `${j}`)));
    select.addEventListener("change", () => chooseScenario());
    $("horizon").addEventListener("change", schedule);
    $("run").addEventListener("click", schedule);
    $("csv").addEventListener("click", download);
    $("reset").addEventListener("click", () => chooseScenario());
    $("joint").addEventListener("change", drawPlots);
    $("logd").addEventListener("change", drawPlots);
    $("loge").addEventListener("change", drawPlots);
    $("time").addEventListener("input", () => { view.k = +$("time").value; drawArm(); });
    let playing = null;
    $("play").addEventListener("click", () => {
      if (playing) { cancelAnimationFrame(playing); playing = null; $("play").textContent = "Play"; return; }
      $("play").textContent = "Pause";
      const step = () => {
        if (!result) return;
        view.k = (view.k + Math.max(1, Math.round(result.rows / 300))) % result.rows;
        $("time").value = view.k;
        drawArm();
        playing = requestAnimationFrame(step);
      };
      playing = requestAnimationFrame(step);
    });
    const arm = $("arm");
    let drag = null;
    arm.addEventListener("pointerdown", (ev) => { drag = [ev.clientX, ev.clientY]; arm.setPointerCapture(ev.pointerId); });
    arm.addEventListener("pointerup", () => { drag = null; });
    arm.addEventListener("pointermove", (ev) => {
      if (!drag) return;
      view.yaw += (ev.clientX - drag[0]) * 0.01;
      view.pitch = Math.max(-1.5, Math.min(1.5, view.pitch + (ev.clientY - drag[1]) * 0.01));
      drag = [ev.clientX, ev.clientY];
      drawArm();
    });
    arm.addEventListener("keydown", (ev) => {  // the view turns with the keyboard too
      const turn = { ArrowLeft: [-0.1, 0], ArrowRight: [0.1, 0], ArrowUp: [0, 0.1], ArrowDown: [0, -0.1] }[ev.key];
      if (!turn) return;
      ev.preventDefault();
      view.yaw += turn[0];
      view.pitch = Math.max(-1.5, Math.min(1.5, view.pitch + turn[1]));
      drawArm();
    });
    window.addEventListener("resize", drawPlots);
    chooseScenario(link.settings);
  }

  // The run as CSV: a header of the time and every output, a row per sample, each number
  // written to the digits that read back to it.
  function csv() {
    if (!result) return "";
    const labels = Object.keys(result.scenario.outputs);
    const columns = labels.map((label) => series(result, label));
    const lines = [["time", ...labels].join(",")];
    for (let j = 0; j < result.rows; j++) {
      lines.push([+(j * SITE.period).toFixed(10), ...columns.map((c) => c[j])].join(","));
    }
    return lines.join("\n") + "\n";
  }

  function download() {
    const link = document.createElement("a");
    link.href = URL.createObjectURL(new Blob([csv()], { type: "text/csv" }));
    link.download = `fismc_${$("scenario").value}.csv`;
    link.click();
    URL.revokeObjectURL(link.href);
  }

  // What tests and curious readers can call from the console.
  window.fismc = { simulate, table3, tubes, csv, get result() { return result; }, get view() { return { ...view }; } };
  setup();
})();
