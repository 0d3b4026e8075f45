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
  const { sized, SvgContext, plot, placeLabels } = window.FISMC_DRAW;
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

  // The page computes for at most this long before it lets the browser answer its input.
  const SLICE_MS = 20;
  const queues = {};  // a module runs one run at a time: a run waits for the one before

  // A turn back to the browser: its input at once (scheduler.yield, where there is one),
  // and a task's end every FRAME_MS, so that it also draws.
  const FRAME_MS = 60;
  let lastTask = 0;
  function yieldToBrowser() {
    if (window.scheduler && scheduler.yield && performance.now() - lastTask < FRAME_MS) return scheduler.yield();
    lastTask = performance.now();
    return new Promise((resolve) => {
      const channel = new MessageChannel();
      channel.port1.onmessage = () => resolve();
      channel.port2.postMessage(null);
    });
  }

  // One run from t = 0 to T: every output at t = 0, period, ..., T (fismc/web/c/web.c),
  // stepped in slices of SLICE_MS between which the page answers its input. Returns null
  // if `cancelled()` turns true between two slices (a newer run replaces this one).
  async function simulate(key, settings, T, { cancelled = () => false, progress = () => {} } = {}) {
    const scenario = check(key, settings, T);
    settings = { ...settings };  // as they were asked, whatever changes while it runs
    const before = queues[scenario.module];
    let release;
    queues[scenario.module] = new Promise((resolve) => { release = resolve; });
    await before;
    try {
      const e = await load(key);
      if (e.fismc_web_new() !== 0) throw new Error("the model has no memory left");
      for (const [name, value] of Object.entries(settings)) {
        const param = scenario.params[name];
        if (param) for (const vr of param.vrs) e.fismc_web_set(vr, value);
      }
      const expected = Math.floor(T / SITE.period + 1e-9) + 1;
      const start = performance.now();
      if (e.fismc_web_start(T, SITE.period) < 0) throw new Error("the model has no memory left");
      let rows = 0, chunk = 8, busy = 0;
      while (!e.fismc_web_over()) {
        const t0 = performance.now();
        rows = e.fismc_web_advance(chunk);
        const spent = performance.now() - t0;
        busy += spent;  // the next slice as long as SLICE_MS, growing at most fourfold
        chunk = Math.max(1, Math.min(4 * chunk, Math.floor((chunk * SLICE_MS) / Math.max(spent, 0.1))));
        if (e.fismc_web_over()) break;
        progress(rows / expected);
        await yieldToBrowser();
        if (cancelled()) return null;
      }
      const seconds = (performance.now() - start) / 1000;
      const ny = e.fismc_web_ny();
      const data = new Float64Array(e.memory.buffer, e.fismc_web_samples(), rows * ny).slice();
      const message = rows < expected ? cString(e, e.fismc_web_message()) : "";
      return { key, scenario, T, rows, ny, data, seconds, busy: busy / 1000, message, settings };
    } finally {
      release();
    }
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
  let armLabels = [];

  function drawArm(surface) {
    const { ctx, width, height } = surface;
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
    ctx.font = "12px system-ui, sans-serif";
    ctx.lineWidth = 1;
    const labels = [];
    for (const [axis, name] of [[[0.3, 0, 0], "x"], [[0, 0.3, 0], "y"], [[0, 0, 0.3], "z"]]) {
      const [x0, y0] = screen([0, 0, 0]), [x1, y1] = screen(axis);
      ctx.strokeStyle = "#999";
      ctx.beginPath(); ctx.moveTo(x0, y0); ctx.lineTo(x1, y1); ctx.stroke();
      labels.push({ text: name, x: x1, y: y1, colour: "#666" });
    }
    const path = (run, rows, upto, colour, dash) => {
      ctx.strokeStyle = colour;
      ctx.setLineDash(dash);
      ctx.beginPath();
      for (let j = 0; j <= Math.min(upto, run.rows - 1); j++) {
        const [x, y] = screen([rows[0][j], rows[1][j], rows[2][j]]);
        if (j) ctx.lineTo(x, y); else ctx.moveTo(x, y);
      }
      ctx.stroke();
      ctx.setLineDash([]);
    };
    path(result, pd, result.rows - 1, "#aaa", [4, 4]);
    const compared = other();
    if (compared) {
      ctx.globalAlpha = 0.4;
      path(compared, signal(compared, "p", 3), k, COLOURS[1], []);
      ctx.globalAlpha = 1;
    }
    path(result, p, k, COLOURS[0], []);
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
    ctx.lineCap = "butt";
    const [tx, ty] = screen([pd[0][k], pd[1][k], pd[2][k]]);
    ctx.fillStyle = COLOURS[3];
    ctx.beginPath(); ctx.arc(tx, ty, 4, 0, 2 * Math.PI); ctx.fill();
    // the current, along x: an arrow from the base, as long as 10 s of its flow
    const u = result.settings.current || 0;
    if (u > 0) {
      const [x0, y0] = screen([0, 0, 0]), [x1, y1] = screen([10 * u, 0, 0]);
      const a = Math.atan2(y1 - y0, x1 - x0);
      ctx.strokeStyle = ctx.fillStyle = "#1f77b4";
      ctx.lineWidth = 2;
      ctx.beginPath(); ctx.moveTo(x0, y0); ctx.lineTo(x1, y1); ctx.stroke();
      ctx.beginPath(); ctx.moveTo(x1, y1);
      ctx.lineTo(x1 - 9 * Math.cos(a - 0.4), y1 - 9 * Math.sin(a - 0.4));
      ctx.lineTo(x1 - 9 * Math.cos(a + 0.4), y1 - 9 * Math.sin(a + 0.4)); ctx.fill();
      labels.push({ text: `current ${u} m/s`, x: x1, y: y1, colour: "#1f77b4" });
    }
    const boxes = placeLabels(ctx, labels);
    if (!surface.canvas) return;
    armLabels = labels.map((l, i) => ({ text: l.text, x: l.x, y: l.y, box: boxes[i] }));
    const t = (k * SITE.period).toFixed(1);
    $("clock").textContent = `t = ${t} s`;
    const at = (rows) => rows.map((r) => r[k].toFixed(3)).join(", ");
    const miss = Math.hypot(...[0, 1, 2].map((i) => p[i][k] - pd[i][k]));
    surface.canvas.setAttribute("aria-label", `The arm at t = ${t} s: end effector at (${at(p)}) m, ` +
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

  // The run compared with this one: the pinned run, else the one before it (if shown).
  let previous = null, pinned = null;
  const sameRun = (a, b) => a.key === b.key && a.T === b.T && JSON.stringify(a.settings) === JSON.stringify(b.settings);

  function other() {
    return $("overlay").checked ? pinned || previous : null;
  }

  // What sets `run` apart from `against`: its scenario, horizon and the values that differ.
  function describe(run, against) {
    const parts = [];
    if (run.key !== against.key) parts.push(run.scenario.label);
    if (run.T !== against.T) parts.push(`T = ${run.T} s`);
    for (const [name, v] of Object.entries(run.settings)) {
      if (against.settings[name] !== v) parts.push(`${name} = ${+v.toPrecision(4)}`);
    }
    return parts.length ? parts.join(", ") : "the same settings";
  }

  // The compared run's name ("previous run: Kp = 10"), or "" without one.
  function comparedName() {
    const compared = other();
    return compared ? `${pinned ? "pinned" : "previous"} run: ${describe(compared, result)}` : "";
  }

  function showCompared() {
    const name = comparedName(), row = $("other");
    row.hidden = !name;
    if (!name) return;
    row.querySelector("th").textContent = name;
    show("other", table3(other()));
  }

  // The plots' time window [t0, t1] (the whole run unless zoomed) and its controls.
  let span = null;

  function timeWindow() {
    if (!span) return [0, result.T];
    return [Math.max(0, span[0]), Math.min(result.T, span[1])];
  }

  function setWindow(t0, t1) {
    const T = result.T, least = 10 * SITE.period;
    t1 = Math.min(T, Math.max(t1, Math.min(T, t0 + least)));
    t0 = Math.max(0, Math.min(t0, t1 - least));
    span = t0 <= 0 && t1 >= T ? null : [t0, t1];
    drawPlots();
  }

  function zoom(factor, centre) {
    const [t0, t1] = timeWindow();
    centre = centre === undefined ? (t0 + t1) / 2 : centre;
    setWindow(centre - (centre - t0) * factor, centre + (t1 - centre) * factor);
  }

  function pan(fraction) {
    const [t0, t1] = timeWindow();
    const shift = Math.max(-t0, Math.min(result.T - t1, fraction * (t1 - t0)));
    setWindow(t0 + shift, t1 + shift);
  }

  // The runs a plot draws: the compared one (faint) first, then this one.
  function drawnRuns() {
    return [[other(), true], [result, false]].filter(([run]) => run);
  }

  // Each plot draws on a surface (a canvas's, or an SVG's for a download).
  const DRAW = {
    errors(surface, window, compared) {
      const loge = $("loge").checked;
      const lines = [];
      for (const [run, faint] of drawnRuns()) {
        const p = signal(run, "p", 3), pd = signal(run, "p_d", 3);
        ["x", "y", "z"].forEach((axis, i) => {
          const e = p[i].map((v, k) => 1000 * (loge ? Math.abs(v - pd[i][k]) : v - pd[i][k]));
          lines.push({ y: e, colour: COLOURS[i], name: loge ? `|e_${axis}|` : `e_${axis}`, faint });
        });
      }
      plot(surface, lines, { period: SITE.period, ylabel: "mm", log: loge, window, compared });
    },
    disturbance(surface, window, compared) {
      const j = +$("joint").value;
      const log = $("logd").checked && !!series(result, `d_hat[${j}]`);
      const lines = [];
      for (const [run, faint] of drawnRuns()) {
        const d = series(run, `d[${j}]`), dhat = series(run, `d_hat[${j}]`);
        if (log) {
          if (dhat) lines.push({ y: d.map((v, k) => Math.abs(v - dhat[k])), colour: COLOURS[3], name: `|d − d̂|, joint ${j + 1}`, faint });
          continue;
        }
        lines.push({ y: d, colour: "#222", name: `d, joint ${j + 1}` + (dhat ? "" : " (no observer: d̂ = 0)"), faint });
        if (dhat) lines.push({ y: dhat, colour: COLOURS[1], name: "d̂ (observer)", dash: [6, 3], faint });
      }
      plot(surface, lines, { period: SITE.period, ylabel: "rad/s²", log, window, compared });
    },
    torque(surface, window, compared) {
      const j = +$("joint").value;
      const lines = drawnRuns().map(([run, faint]) =>
        ({ y: series(run, `tau[${j}]`), colour: COLOURS[2], name: `τ, joint ${j + 1}`, faint }));
      plot(surface, lines, { period: SITE.period, ylabel: "N m", window, compared });
    },
    arm: (surface) => drawArm(surface),
  };

  function draw(id, surface) {
    const name = comparedName();
    DRAW[id](surface, timeWindow(), name && `faint: ${name}`);
  }

  function drawPlots() {
    if (!result) return;
    showCompared();
    const [t0, t1] = timeWindow();
    $("from").value = +t0.toFixed(2);
    $("to").value = +t1.toFixed(2);
    $("from").max = $("to").max = result.T;
    for (const id of Object.keys(DRAW)) draw(id, sized($(id)));
  }

  function drawArmOnly() {
    if (result) draw("arm", sized($("arm")));
  }

  // A plot as an SVG document, drawn by the code that draws it on the screen.
  function svg(id) {
    const canvas = $(id);
    const surface = { ctx: null, width: Math.max(canvas.clientWidth, 200), height: Math.max(canvas.clientHeight, 120) };
    surface.ctx = new SvgContext(surface.width, surface.height);
    draw(id, surface);
    return surface.ctx.svg();
  }

  function save(blob, name) {
    const link = document.createElement("a");
    link.href = URL.createObjectURL(blob);
    link.download = name;
    link.click();
    setTimeout(() => URL.revokeObjectURL(link.href), 0);
  }

  function exportPlot(id, format) {
    if (!result) return;
    const name = `fismc_${result.key}_${id}.${format}`;
    if (format === "svg") save(new Blob([svg(id)], { type: "image/svg+xml" }), name);
    else $(id).toBlob((blob) => save(blob, name), "image/png");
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

  // A run replaced by a newer request (a slider moved on) stops at its next slice.
  async function run() {
    running = true;
    const key = $("scenario").value;
    const T = +$("horizon").value;
    $("status").className = "";
    $("status").textContent = "Running...";
    let replaced = false;
    try {
      const progress = (done) => { $("status").textContent = `Running... ${Math.floor(100 * done)} %`; };
      const made = await simulate(key, values, T, { cancelled: () => pending, progress });
      replaced = !made;
      if (made) {
        if (result && !sameRun(result, made)) previous = result;
        if (result && made.T !== result.T) span = null;  // a zoom is of one horizon
        result = made;
        show("ours", table3(result));
        const done = ((result.rows - 1) * SITE.period).toFixed(1);
        if (result.message) {
          $("status").className = "error";
          $("status").textContent = `The run stopped: ${result.message}. Shown: the ${done} s it made.`;
        } else {
          $("status").textContent = `${T} s simulated in ${result.seconds.toFixed(2)} s, in this page.` +
            (T === SITE.horizon ? "" : " Table 3 is the paper's over 300 s.");
        }
        history.replaceState(null, "", linkOf(key, T));
        $("time").max = Math.max(result.rows - 1, 0);
        view.k = Math.min(view.k, result.rows - 1);
        $("time").value = view.k;
        drawPlots();
      }
    } catch (error) {
      $("status").className = "error";
      $("status").textContent = `${error.message}`;
    }
    running = false;
    if (!replaced) document.body.dataset.runs = `${(+document.body.dataset.runs || 0) + 1}`;
    if (pending) { pending = false; schedule(); }
  }

  let queued = false;
  function schedule() {  // one run at a time; requests while one goes on make one more
    if (running) { pending = true; return; }
    if (queued) return;
    queued = true;
    setTimeout(() => { queued = false; run(); }, 0);
  }

  // The time plots zoom and pan: with the keyboard (+, -, arrows, 0), the pointer (drag,
  // ctrl + wheel or a pinch, double-click for the whole run) and the window's inputs.
  function zoomable(canvas) {
    const timeAt = (x) => {
      const f = canvas.frame;
      return f.t0 + ((x - canvas.getBoundingClientRect().left - f.left) / f.w) * (f.t1 - f.t0);
    };
    canvas.addEventListener("keydown", (ev) => {
      const act = { "+": () => zoom(0.5), "=": () => zoom(0.5), "-": () => zoom(2), ArrowLeft: () => pan(-0.2),
        ArrowRight: () => pan(0.2), 0: () => setWindow(0, result.T), Home: () => setWindow(0, result.T) }[ev.key];
      if (!act || !result) return;
      ev.preventDefault();
      act();
    });
    canvas.addEventListener("wheel", (ev) => {
      if (!ev.ctrlKey || !result || !canvas.frame) return;
      ev.preventDefault();
      zoom(Math.exp(ev.deltaY * 0.005), timeAt(ev.clientX));
    }, { passive: false });
    let grab = null;
    canvas.addEventListener("pointerdown", (ev) => { grab = ev.clientX; canvas.setPointerCapture(ev.pointerId); });
    canvas.addEventListener("pointerup", () => { grab = null; });
    canvas.addEventListener("pointermove", (ev) => {
      if (grab === null || !canvas.frame) return;
      const f = canvas.frame;
      pan(((grab - ev.clientX) / f.w));
      grab = ev.clientX;
    });
    canvas.addEventListener("dblclick", () => result && setWindow(0, result.T));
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
    $("csv").addEventListener("click", () => result && save(new Blob([csv()], { type: "text/csv" }), `fismc_${result.key}.csv`));
    $("reset").addEventListener("click", () => chooseScenario());
    for (const id of ["joint", "logd", "loge", "overlay"]) $(id).addEventListener("change", drawPlots);
    $("pin").addEventListener("click", () => {
      pinned = pinned ? null : result;
      $("pin").setAttribute("aria-pressed", `${!!pinned}`);
      $("pin").textContent = pinned ? "Unpin the run" : "Pin this run";
      drawPlots();
    });
    for (const tools of document.querySelectorAll(".tools[data-plot]")) {  // Save: PNG, SVG
      tools.append("Save the plot: ");
      for (const format of ["png", "svg"]) {
        const button = document.createElement("button");
        Object.assign(button, { type: "button", textContent: format.toUpperCase() });
        Object.assign(button.dataset, { plot: tools.dataset.plot, format });
        button.setAttribute("aria-label", `Save the ${tools.dataset.name} plot as ${format.toUpperCase()}`);
        button.addEventListener("click", () => exportPlot(tools.dataset.plot, format));
        tools.append(button, " ");
      }
    }
    for (const id of ["errors", "disturbance", "torque"]) zoomable($(id));
    const typed = () => {
      if (!result) return;
      const t0 = $("from").valueAsNumber, t1 = $("to").valueAsNumber;
      if (t0 >= 0 && t1 <= result.T && t1 > t0) {
        setWindow(t0, t1);
        return;
      }
      $("status").className = "error";
      $("status").textContent = `The time shown must run from a time to a later one within ` +
        `0-${result.T} s, got ${$("from").value || "nothing"} to ${$("to").value || "nothing"} s.`;
    };
    $("from").addEventListener("change", typed);
    $("to").addEventListener("change", typed);
    $("whole").addEventListener("click", () => result && setWindow(0, result.T));
    $("time").addEventListener("input", () => { view.k = +$("time").value; drawArmOnly(); });
    let playing = null;
    $("play").addEventListener("click", () => {
      if (playing) { cancelAnimationFrame(playing); playing = null; $("play").textContent = "Play"; return; }
      $("play").textContent = "Pause";
      const step = () => {
        if (!result) return;
        view.k = (view.k + Math.max(1, Math.round(result.rows / 300))) % result.rows;
        $("time").value = view.k;
        drawArmOnly();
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
      drawArmOnly();
    });
    arm.addEventListener("keydown", (ev) => {  // the view turns with the keyboard too
      const turn = { ArrowLeft: [-0.1, 0], ArrowRight: [0.1, 0], ArrowUp: [0, 0.1], ArrowDown: [0, -0.1] }[ev.key];
      if (!turn) return;
      ev.preventDefault();
      view.yaw += turn[0];
      view.pitch = Math.max(-1.5, Math.min(1.5, view.pitch + turn[1]));
      drawArmOnly();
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

  // What tests and curious readers can call from the console.
  window.fismc = {
    simulate, table3, tubes, csv, svg,
    get result() { return result; },
    get compared() { return other(); },
    get view() { return { ...view }; },
    get window() { return result ? timeWindow() : null; },
    get labels() { return armLabels.map((l) => ({ ...l })); },
  };
  setup();
})();
