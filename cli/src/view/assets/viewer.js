/* Brooks episode viewer: the browser side of `brooks view`.
 *
 * The page data it reads (PageData, TraceIndex, EpisodeView) and the test hook it exposes
 * (window.brooksView) are specified in cli/src/view/PAGE.md, format "brooks-view/1".
 * Change that file and this one together.
 *
 * Shape: one `state` object; `draw()` renders every column at `state.step` synchronously.
 * What does not change with the step (arena objects, waterfall images, the driver ribbon)
 * is drawn once per layout, so a frame costs O(step) for the path and O(bins) for the ears.
 */
(function () {
  "use strict";

  // ---- test hook, installed first so that errors while loading are recorded ---------------
  const hook = { ready: false, firstFrameMs: null, errors: [], warnings: [] };
  window.brooksView = hook;
  window.addEventListener("error", (e) => {
    hook.errors.push(String(e.message || (e.error && e.error.message) || "error"));
  });
  window.addEventListener("unhandledrejection", (e) => {
    const r = e.reason;
    hook.errors.push("unhandled rejection: " + String(r && r.message ? r.message : r));
  });

  // ---- constants --------------------------------------------------------------------------
  const FORMAT = "brooks-view/1";
  const LOOP_COLORS = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd",
    "#8c564b", "#e377c2", "#17becf", "#bcbd22"];
  const FUSED_COLOR = "#8a9099";
  const CLASS_COLORS = ["#5b8cc8", "#d4a33b", "#6aab4f", "#c4664d", "#4fa89c",
    "#a77bbd", "#b5ad3c", "#8b939c"];
  const EVENT_STYLE = {
    collision: { color: "#d62728", mark: "x", glyph: "✕" },
    capture: { color: "#1e9e3a", mark: "o", glyph: "●" },
    contact: { color: "#1e9e3a", mark: "o", glyph: "●" },
    boundary: { color: "#e07b00", mark: "s", glyph: "■" },
  };
  const OTHER_EVENT = { color: "#6b7280", mark: "d", glyph: "◆" };
  const SCORE_LABEL = { q_values: "Q-values", utilities: "utilities", layer_activity: "layer activity" };
  const EAR_COLORS = ["#1f6feb", "#d9480f"]; // left, right
  const BASE_RATE = 50; // steps per second at 1×
  const THUMB = 14; // the slider thumb's width in px (viewer.css); marks align with its centre
  const FALL_T = 16, FALL_B = 4; // waterfall margins above (ear labels) and below the panels
  const NO_PERCEPT = "This trace has no percepts; record with " +
    "<code>brooks run SPEC --trace FILE --trace-percepts</code>.";

  // ---- small helpers ----------------------------------------------------------------------
  const $ = (sel) => document.querySelector(sel);
  const finite = (v) => typeof v === "number" && Number.isFinite(v);
  const clamp = (v, lo, hi) => Math.max(lo, Math.min(hi, v));
  const at = (arr, t) => (arr && t >= 0 && t < arr.length ? arr[t] : null);
  // Loops are coloured by name, the same name the same colour in every column: two traces
  // of different loop sets (or orders) are compared loop by loop, not position by position.
  const loopSlots = new Map();
  const loopSlot = (name) => {
    if (!loopSlots.has(name)) loopSlots.set(name, loopSlots.size);
    return loopSlots.get(name);
  };
  const loopColor = (v, i) =>
    (i == null || i < 0 ? FUSED_COLOR : LOOP_COLORS[loopSlot(loopName(v, i)) % LOOP_COLORS.length]);
  const classColor = (i) => CLASS_COLORS[Math.abs(i | 0) % CLASS_COLORS.length];
  // A class's default colour by its role in the task: what may be touched (food, a goal) in
  // the target's gold, obstacles in the palette by class.
  const GOAL_COLOR = "#d4a000";
  const HEX = /^#[0-9a-fA-F]{6}$/;
  const classColorOf = (arena, i) => {
    const c = arena && arena.classes && arena.classes[i];
    if (c && typeof c.colour === "string" && HEX.test(c.colour)) return c.colour; // as it declares
    return c && (c.role === "food" || c.role === "goal") ? GOAL_COLOR : classColor(i);
  };
  const eventStyle = (kind) => EVENT_STYLE[kind] || OTHER_EVENT;
  const swatch = (color, cls) => `<i class="${cls || "sw"}" style="--c:${color}"></i>`;

  function esc(s) {
    const map = { "&": "&amp;", "<": "&lt;", ">": "&gt;", '"': "&quot;", "'": "&#39;" };
    return String(s).replace(/[&<>"']/g, (c) => map[c]);
  }

  // Four significant digits, without the zeros toPrecision pads with ("0.5", not "0.5000").
  function fmt(v) {
    if (!finite(v)) return "—";
    if (v === 0) return "0";
    const s = v.toPrecision(4);
    return s.includes("e") || !s.includes(".") ? s : s.replace(/\.?0+$/, "");
  }

  function rgba(hex, a) {
    const n = parseInt(hex.slice(1), 16);
    return `rgba(${n >> 16},${(n >> 8) & 255},${n & 255},${a})`;
  }

  function loopName(v, i) {
    if (i == null) return "—";
    if (i < 0) return "fused";
    return v.loops && v.loops[i] != null ? v.loops[i] : `loop ${i}`;
  }

  // Sizes a canvas for a CSS box at the device pixel ratio; the context draws in CSS px.
  function fitCanvas(canvas, w, h) {
    const dpr = window.devicePixelRatio || 1;
    canvas.style.width = w + "px";
    canvas.style.height = h + "px";
    canvas.width = Math.max(1, Math.round(w * dpr));
    canvas.height = Math.max(1, Math.round(h * dpr));
    const g = canvas.getContext("2d");
    g.setTransform(dpr, 0, 0, dpr, 0, 0);
    return { canvas, g, W: w, H: h, dpr };
  }

  // Stroke or fill the current path; canvas styles are set right where they are used.
  function stroke(g, color, width) {
    g.strokeStyle = color;
    g.lineWidth = width;
    g.stroke();
  }
  function fill(g, color) {
    g.fillStyle = color;
    g.fill();
  }

  function clear(c) {
    c.g.setTransform(1, 0, 0, 1, 0, 0);
    c.g.clearRect(0, 0, c.canvas.width, c.canvas.height);
    c.g.setTransform(c.dpr, 0, 0, c.dpr, 0, 0);
  }

  // ---- state ------------------------------------------------------------------------------
  const state = {
    page: null,
    served: false,
    cache: new Map(), // "trace/episode" -> Promise<{p} | {missing}>
    episode: null,
    views: [], // per trace: {p: prepared episode} or {missing: html}
    cols: [], // per trace: DOM and canvases
    step: 0,
    maxLen: 0,
    diff: null,
    filter: "",
    warning: "", // shown above the columns while the page is up (a format mismatch)
    playing: false,
    speed: 1,
    last: 0,
    carry: 0,
    token: 0,
  };
  const firstP = () => (state.views[0] && state.views[0].p) || null;
  const localStep = (p) => Math.min(state.step, p.n - 1); // shorter traces hold their last step

  // ---- loading ----------------------------------------------------------------------------
  function readInline() {
    const node = document.getElementById("brooks-data");
    const text = node ? node.textContent.trim() : "";
    return text ? JSON.parse(text) : null;
  }

  async function fetchJSON(url) {
    const r = await fetch(url, { cache: "no-cache" });
    if (!r.ok) throw new Error(`${url}: HTTP ${r.status}`);
    return r.json();
  }

  const indexEntry = (ti, k) => {
    const tr = state.page.traces[ti];
    return tr && (tr.episodes || []).find((e) => e.episode === k);
  };
  const available = (e) => !!e && (state.served || e.inline !== false);

  // One promise per (trace, episode): a missing episode resolves to a note for its column.
  function loadView(ti, k) {
    const key = `${ti}/${k}`;
    if (state.cache.has(key)) return state.cache.get(key);
    const name = esc(state.page.traces[ti].name);
    const entry = indexEntry(ti, k);
    let pr;
    if (!entry) {
      pr = Promise.resolve({ missing: `<b>${name}</b> has no episode ${k}.` });
    } else if (state.served) {
      pr = fetchJSON(`episode/${ti}/${k}.json`).then((v) => ({ p: prepare(v) })).catch((err) => {
        state.cache.delete(key); // let a later selection retry
        return { missing: `Could not load episode ${k}: ${esc(err.message)}`, failed: err.message };
      });
    } else {
      const v = (state.page.episodes || {})[key];
      pr = Promise.resolve(v ? { p: prepare(v) } : { missing: notInline(name, k) });
    }
    state.cache.set(key, pr);
    return pr;
  }

  const notInline = (name, k) => `Episode ${k} of <b>${name}</b> is not in this file; ` +
    `<code>brooks view ${name} --episode ${k}</code> or <code>--serve</code> shows it.`;

  // Per-episode derived data, computed once when the episode is loaded.
  function prepare(v) {
    const n = Math.max(0, v.n | 0);
    const ret = new Float64Array(n);
    let acc = 0;
    for (let t = 0; t < n; t++) {
      const r = at(v.reward, t);
      if (finite(r)) acc += r;
      ret[t] = acc;
    }
    return {
      v, n, ret,
      life: byStep(v.lifecycle),
      events: byStep(v.events),
      bounds: worldBounds(v),
      pmax: perceptMax(v.percept),
      hasFused: (v.driver || []).some((d) => d === -1),
    };
  }

  function byStep(list) {
    const m = new Map();
    for (const e of list || []) {
      if (!m.has(e.step)) m.set(e.step, []);
      m.get(e.step).push(e);
    }
    return m;
  }

  function perceptMax(pc) {
    let m = 0;
    if (!pc) return m;
    for (const arr of [pc.left, pc.right]) for (const x of arr || []) if (finite(x) && x > m) m = x;
    return m;
  }

  // The box holding the objects, the whole path, the start and the targets, plus a margin;
  // fixed per episode so the view does not move while playing.
  function worldBounds(v) {
    const b = { x0: Infinity, y0: Infinity, x1: -Infinity, y1: -Infinity };
    const add = (x, y) => {
      if (!finite(x) || !finite(y)) return;
      b.x0 = Math.min(b.x0, x); b.x1 = Math.max(b.x1, x);
      b.y0 = Math.min(b.y0, y); b.y1 = Math.max(b.y1, y);
    };
    if (v.start) add(v.start.x, v.start.y);
    for (let t = 0; t < (v.x || []).length; t++) add(v.x[t], at(v.y, t));
    if (v.target) for (let t = 0; t < (v.target.x || []).length; t++) add(v.target.x[t], at(v.target.y, t));
    if (v.arena) {
      for (const o of v.arena.objects || []) {
        const c = v.arena.classes[o.class];
        const r = c && finite(c.contact_radius_m) ? c.contact_radius_m : 0;
        add(o.x - r, o.y - r);
        add(o.x + r, o.y + r);
      }
    }
    if (!finite(b.x0)) return { x0: -1, y0: -1, x1: 1, y1: 1 };
    const m = Math.max(b.x1 - b.x0, b.y1 - b.y0, 0.5) * 0.05 + 0.1;
    return { x0: b.x0 - m, y0: b.y0 - m, x1: b.x1 + m, y1: b.y1 + m };
  }

  // Two traces' first step where the arbiter chose differently: another driver, or both
  // fused and a different command. Only steps both traces have are compared.
  function firstDifference(a, b) {
    const n = Math.min(a.n, b.n);
    const ca = a.v.command || {}, cb = b.v.command || {};
    // Drivers by name: the same loop may sit at another index in the other trace.
    const name = (v, d) => (d == null ? null : d < 0 ? "fused" : loopName(v, d));
    for (let t = 0; t < n; t++) {
      const da = at(a.v.driver, t), db = at(b.v.driver, t);
      if (name(a.v, da) !== name(b.v, db)) return t;
      if (da === -1 && (at(ca.linear, t) !== at(cb.linear, t) || at(ca.angular, t) !== at(cb.angular, t))) return t;
    }
    return null;
  }

  // ---- episode selection ------------------------------------------------------------------
  async function showEpisode(k) {
    const page = state.page;
    const entry = page && page.traces.length ? indexEntry(0, k) : null;
    if (!entry) throw new Error(`no episode ${k} in the first trace`);
    if (!available(entry)) throw new Error(`episode ${k} is not in this file (use --episode ${k} or --serve)`);
    const token = ++state.token;
    pause();
    const views = await Promise.all(page.traces.map((_, ti) => loadView(ti, k)));
    if (token !== state.token) return state.episode; // a later selection superseded this one
    if (views[0].failed) throw new Error(`episode ${k}: ${views[0].failed}`);
    problem(state.warning);
    state.episode = k;
    state.views = views;
    for (const r of views) if (r.p) (r.p.v.loops || []).forEach(loopSlot);
    state.step = 0;
    state.maxLen = Math.max(0, ...views.map((r) => (r.p ? r.p.n : 0)));
    const [a, b] = views;
    state.diff = a && b && a.p && b.p ? firstDifference(a.p, b.p) : null;
    syncPicker();
    buildColumns();
    layoutAll();
    draw();
    markReady();
    return k;
  }

  function markReady() {
    if (hook.ready) return;
    hook.firstFrameMs = performance.now();
    hook.ready = true;
  }

  // ---- header: picker and filter ----------------------------------------------------------
  function setupPickers() {
    const eps = (state.page.traces[0] && state.page.traces[0].episodes) || [];
    const counts = new Map();
    for (const e of eps) counts.set(e.outcome, (counts.get(e.outcome) || 0) + 1);
    const filter = $("#filter");
    for (const [o, c] of counts) filter.add(new Option(`${o} (${c})`, o));
    filter.addEventListener("change", () => {
      filter.blur(); // give the arrow keys back to the timeline
      state.filter = filter.value;
      syncPicker();
      const shown = eps.filter((e) => matches(e) && available(e));
      if (shown.length && !shown.some((e) => e.episode === state.episode)) pick(shown[0].episode);
    });
    $("#episode").addEventListener("change", (e) => { e.target.blur(); pick(Number(e.target.value)); });
    if (!state.served && eps.some((e) => e.inline === false)) {
      const note = $("#note");
      note.innerHTML = "Greyed-out episodes are not in this file; " +
        "<code>brooks view TRACE --episode K</code> or <code>brooks view --serve TRACE</code> shows them.";
      note.hidden = false;
    }
  }

  const matches = (e) => !state.filter || e.outcome === state.filter;

  function pick(k) {
    showEpisode(k).catch((err) => {
      problem(err.message);
      syncPicker(); // back to the episode still shown
    });
  }

  // Rebuilds the picker's options for the filter; the shown episode stays listed.
  function syncPicker() {
    const sel = $("#episode");
    const eps = (state.page.traces[0] && state.page.traces[0].episodes) || [];
    sel.textContent = "";
    for (const e of eps) {
      if (!matches(e) && e.episode !== state.episode) continue;
      const off = !available(e);
      const o = new Option(`episode ${e.episode} · ${e.outcome} · ${e.steps} steps${off ? " · not in file" : ""}`, e.episode);
      o.disabled = off;
      sel.add(o);
    }
    if (!sel.options.length) sel.add(new Option("no episodes", ""));
    if (state.episode != null) sel.value = String(state.episode);
  }

  function problem(msg) {
    const p = $("#problem");
    p.textContent = msg;
    p.hidden = !msg;
  }

  // ---- columns ----------------------------------------------------------------------------
  function buildColumns() {
    const main = $("#columns");
    main.textContent = "";
    main.style.setProperty("--cols", String(Math.max(1, state.views.length)));
    state.cols = state.views.map((r, ti) => buildColumn(ti, r));
    for (const c of state.cols) main.appendChild(c.root);
  }

  function buildColumn(ti, r) {
    const root = document.createElement("section");
    root.className = "col";
    const tr = state.page.traces[ti];
    const v = r.p && r.p.v;
    const meta = v ? [v.arbiter, v.experiment, `episode ${v.episode}`, `seed ${v.seed}`, `${r.p.n} steps`]
      .filter((x) => x != null).map(esc).join(" · ") : "";
    const badge = v ? `<span class="badge ${outcomeClass(v.outcome, ti)}">${esc(v.outcome)}</span>` : "";
    root.innerHTML = `<header class="col-head"><h2>${esc(tr.name)}</h2>${badge}<div class="meta">${meta}</div></header>`;
    if (!r.p) {
      root.insertAdjacentHTML("beforeend", `<p class="note missing">${r.missing}</p>`);
      return { root, p: null };
    }
    const chans = (v.channels || []).map((ch, i) =>
      `<figure class="chan-fig"><figcaption>${esc(ch.name)} · ${esc(ch.description)} · steps 0…now, newest at the bottom · dark = loud</figcaption>` +
      `<canvas class="chan" data-i="${i}"></canvas></figure>`).join("");
    const ears = v.percept
      ? `<div class="ears"><figure class="env-fig"><figcaption>envelopes at this step · ${swatch(EAR_COLORS[0], "ln")}left ${swatch(EAR_COLORS[1], "ln")}right</figcaption><canvas class="env"></canvas></figure>` +
        `<figure class="fall-fig"><figcaption>waterfall · steps 0…now, newest at the bottom · dark = loud</figcaption><canvas class="fall"></canvas></figure>${chans}</div>`
      : chans ? `<div class="ears">${chans}</div>` : `<p class="note">${NO_PERCEPT}</p>`;
    // Said where the arena would be: why the run could not be rebuilt.
    const why = !v.arena && v.arena_problem ? `<p class="note arena-problem">${esc(v.arena_problem)}</p>` : "";
    root.insertAdjacentHTML("beforeend", `<div class="col-body"><div class="vis"><div class="arena-box">${why}<canvas class="arena"></canvas></div>` +
      `${legendHtml(r.p)}${ears}</div><div class="panel"></div></div>`);
    const q = (s) => root.querySelector(s);
    return { root, p: r.p, arenaBox: q(".arena-box"), arenaCanvas: q(".arena"), envCanvas: q(".env"), fallCanvas: q(".fall"), panel: q(".panel") };
  }

  // The task's own word on which labels are failures; else a guess by the label's words.
  function outcomeClass(o, ti) {
    const tr = state.page && state.page.traces[ti || 0];
    const declared = tr && (tr.outcomes || []).find((d) => d.name === o);
    if (declared) return declared.failure ? "bad" : "good";
    const s = String(o);
    if (/success|succeeded/.test(s)) return "good";
    if (/collision|fail|boundary/.test(s)) return "bad";
    return "neutral";
  }

  function legendHtml(p) {
    const v = p.v;
    const row = (label, items) => `<div><b>${label}</b><p>${items.join("")}</p></div>`;
    const loops = (v.loops || []).map((name, i) => `<span>${swatch(loopColor(v, i), "ln")}${esc(name)}</span>`);
    if (p.hasFused) loops.push(`<span>${swatch(FUSED_COLOR, "ln")}fused</span>`);
    const rows = [row("loops", loops)];
    if (v.arena) {
      // Only the classes that stand in this arena (a catalog may register many more).
      const present = new Set((v.arena.objects || []).map((o) => o.class));
      const target = v.arena.target ? v.arena.target.class : null;
      if (target != null) present.add(target);
      const cls = (v.arena.classes || [])
        .map((c, i) => (present.has(i)
          ? `<span>${swatch(classColorOf(v.arena, i), "dot")}${esc(c.name)}${i === target ? " (target)" : ""}</span>` : ""))
        .filter(Boolean);
      rows.push(row("objects", cls));
    }
    const marks = ["<span><i class=\"glyph\" style=\"--c:#111827\">▲</i>body</span>"];
    if (v.arena && v.arena.view) marks.push(`<span>${swatch("rgba(31,111,235,0.3)", "dot")}field of view</span>`);
    if (v.target) marks.push("<span><i class=\"glyph\" style=\"--c:#d4a000\">★</i>target</span>");
    for (const kind of new Set((v.events || []).map((e) => e.kind))) {
      const s = eventStyle(kind);
      marks.push(`<span><i class="glyph" style="--c:${s.color}">${s.glyph}</i>${esc(kind)}</span>`);
    }
    rows.push(row("marks", marks));
    return `<div class="legend">${rows.join("")}</div>`;
  }

  // ---- layout (per episode and per resize) ------------------------------------------------
  function layoutAll() {
    for (const col of state.cols) if (col.p) layoutColumn(col);
    const slider = $("#slider");
    slider.max = String(Math.max(0, state.maxLen - 1));
    slider.disabled = state.maxLen < 2;
    drawRibbon();
    updateDiff();
  }

  function layoutColumn(col) {
    const p = col.p, b = p.bounds;
    const aw = Math.max(120, Math.floor(col.arenaBox.clientWidth));
    const aspect = (b.y1 - b.y0) / (b.x1 - b.x0);
    // Tall enough to read, short enough that the ears stay near the fold.
    const cap = Math.min(aw * 0.95, Math.max(260, window.innerHeight * 0.5));
    const ah = Math.round(clamp(aw * aspect, Math.min(aw * 0.5, cap), cap));
    col.arena = fitCanvas(col.arenaCanvas, aw, ah);
    col.arena.tf = arenaTransform(b, aw, ah);
    col.arena.layer = document.createElement("canvas");
    col.arena.layer.width = col.arenaCanvas.width;
    col.arena.layer.height = col.arenaCanvas.height;
    drawStatic(col);
    layoutChannels(col);
    if (!p.v.percept) return;
    col.env = fitCanvas(col.envCanvas, Math.max(120, Math.floor(col.envCanvas.parentNode.clientWidth)), 150);
    col.fall = fitCanvas(col.fallCanvas, Math.max(120, Math.floor(col.fallCanvas.parentNode.clientWidth)), 200);
    layoutFall(col);
  }

  // World → CSS px: equal aspect, +y up, the bounds centred.
  function arenaTransform(b, W, H) {
    const s = Math.min(W / (b.x1 - b.x0), H / (b.y1 - b.y0));
    const ox = (W - s * (b.x1 - b.x0)) / 2, oy = (H - s * (b.y1 - b.y0)) / 2;
    return {
      s,
      x: (x) => ox + (x - b.x0) * s,
      y: (y) => H - oy - (y - b.y0) * s,
      ix: (px) => b.x0 + (px - ox) / s,
      iy: (py) => b.y0 + (H - oy - py) / s,
    };
  }

  // ---- the arena --------------------------------------------------------------------------
  // Background, grid, objects and start, drawn once per layout into an offscreen layer.
  function drawStatic(col) {
    const c = col.arena, v = col.p.v, tf = c.tf;
    const g = c.layer.getContext("2d");
    g.setTransform(c.dpr, 0, 0, c.dpr, 0, 0);
    g.fillStyle = "#fbfcfd";
    g.fillRect(0, 0, c.W, c.H);
    drawGrid(g, tf, c.W, c.H);
    if (v.arena) drawObjects(g, tf, v.arena);
    if (v.start && finite(v.start.x) && finite(v.start.y)) {
      g.beginPath();
      g.arc(tf.x(v.start.x), tf.y(v.start.y), 5, 0, 2 * Math.PI);
      stroke(g, "#374151", 1.5);
    }
  }

  function niceStep(raw) {
    const p = Math.pow(10, Math.floor(Math.log10(raw)));
    return [1, 2, 5, 10].map((m) => m * p).find((s) => s >= raw);
  }

  // A light metre grid (≥ 48 px apart) and a scale bar, so distances can be read off.
  function drawGrid(g, tf, W, H) {
    const step = niceStep(48 / tf.s);
    g.beginPath();
    // Counted lines, capped: with huge coordinates `x += step` may not change x.
    const x0 = Math.ceil(tf.ix(0) / step), y0 = Math.ceil(tf.iy(H) / step);
    for (let i = 0; i < 500 && (x0 + i) * step <= tf.ix(W); i++) {
      const px = Math.round(tf.x((x0 + i) * step)) + 0.5;
      g.moveTo(px, 0); g.lineTo(px, H);
    }
    for (let i = 0; i < 500 && (y0 + i) * step <= tf.iy(0); i++) {
      const py = Math.round(tf.y((y0 + i) * step)) + 0.5;
      g.moveTo(0, py); g.lineTo(W, py);
    }
    stroke(g, "#e8ebef", 1);
    const len = step * tf.s;
    g.fillStyle = "rgba(251,252,253,0.85)";
    g.fillRect(4, H - 22, len + 44, 18);
    g.fillStyle = "#4b5563";
    g.fillRect(8, H - 12, len, 3);
    g.font = "11px system-ui, sans-serif";
    g.fillText(`${+step.toPrecision(3)} m`, len + 12, H - 8);
  }

  function drawObjects(g, tf, arena) {
    for (const o of arena.objects || []) {
      if (!finite(o.x) || !finite(o.y)) continue;
      const cls = arena.classes[o.class] || {};
      const r = Math.max(2, (finite(cls.contact_radius_m) ? cls.contact_radius_m : 0) * tf.s);
      const color = classColorOf(arena, o.class), px = tf.x(o.x), py = tf.y(o.y);
      g.beginPath();
      if (cls.shape === "square") g.rect(px - r, py - r, 2 * r, 2 * r);
      else if (cls.shape === "diamond") {
        g.moveTo(px, py - r); g.lineTo(px + r, py); g.lineTo(px, py + r); g.lineTo(px - r, py); g.closePath();
      } else g.arc(px, py, r, 0, 2 * Math.PI);
      fill(g, rgba(color, 0.35));
      stroke(g, color, 1);
      if (finite(o.orientation_deg)) {
        // The opening axis, from the centre outwards (degrees counter-clockwise from +x).
        const a = (o.orientation_deg * Math.PI) / 180, len = Math.max(r * 1.8, 9);
        g.beginPath();
        g.moveTo(px, py);
        g.lineTo(px + len * Math.cos(a), py - len * Math.sin(a));
        stroke(g, "#1f2937", 1.5);
      }
    }
  }

  function drawArena(col, t) {
    const c = col.arena, g = c.g, v = col.p.v, tf = c.tf;
    clear(c);
    g.setTransform(1, 0, 0, 1, 0, 0);
    g.drawImage(c.layer, 0, 0);
    g.setTransform(c.dpr, 0, 0, c.dpr, 0, 0);
    const pose = t < 0 ? v.start || {} : { x: at(v.x, t), y: at(v.y, t), heading: at(v.heading, t) };
    const seen = finite(pose.x) && finite(pose.y);
    if (seen && v.arena && v.arena.view) drawCone(g, tf, pose, v.arena.view);
    drawPath(g, tf, v, t);
    drawContacts(g, tf, v, t);
    if (v.target && t >= 0) {
      const x = at(v.target.x, t), y = at(v.target.y, t);
      if (finite(x) && finite(y)) {
        // The target as an object of its class (its contact disc, its opening), and a star.
        const tc = v.arena && v.arena.target;
        if (tc) drawObjects(g, tf, { classes: v.arena.classes, objects: [{ x, y, class: tc.class, orientation_deg: tc.orientation_deg }] });
        drawStar(g, tf.x(x), tf.y(y), 8);
      }
    }
    if (seen) drawBody(g, tf, pose);
  }

  // Segments batched by colour (one stroke per run of one driver); nulls leave gaps.
  function drawPath(g, tf, v, t) {
    g.lineWidth = 2;
    g.lineCap = "round";
    g.lineJoin = "round";
    let px = v.start ? v.start.x : null, py = v.start ? v.start.y : null, cur = null;
    for (let i = 0; i <= t; i++) {
      const x = at(v.x, i), y = at(v.y, i), color = loopColor(v, at(v.driver, i));
      if (color !== cur) {
        if (cur) g.stroke();
        g.beginPath();
        g.strokeStyle = cur = color;
      }
      if (finite(px) && finite(py) && finite(x) && finite(y)) {
        g.moveTo(tf.x(px), tf.y(py));
        g.lineTo(tf.x(x), tf.y(y));
      }
      px = x; py = y;
    }
    if (cur) g.stroke();
  }

  // Every world event so far, at the pose of its step, and a ring on the object it names.
  function drawContacts(g, tf, v, t) {
    const objects = v.arena ? v.arena.objects || [] : [];
    for (const e of v.events || []) {
      if (!(e.step <= t)) continue;
      const style = eventStyle(e.kind);
      const o = e.object != null ? objects[e.object] : null;
      if (o && finite(o.x) && finite(o.y)) {
        const cls = v.arena.classes[o.class] || {};
        const r = Math.max(2, (cls.contact_radius_m || 0) * tf.s) + 3;
        g.beginPath();
        g.arc(tf.x(o.x), tf.y(o.y), r, 0, 2 * Math.PI);
        stroke(g, style.color, 2);
      }
      const x = at(v.x, e.step), y = at(v.y, e.step);
      if (finite(x) && finite(y)) drawMark(g, tf.x(x), tf.y(y), style);
    }
  }

  function drawMark(g, x, y, style) {
    const r = 4.5;
    g.beginPath();
    if (style.mark === "x") {
      g.moveTo(x - r, y - r); g.lineTo(x + r, y + r);
      g.moveTo(x + r, y - r); g.lineTo(x - r, y + r);
    } else if (style.mark === "o") {
      g.arc(x, y, r, 0, 2 * Math.PI);
    } else if (style.mark === "s") {
      g.rect(x - r, y - r, 2 * r, 2 * r);
    } else {
      g.moveTo(x, y - r); g.lineTo(x + r, y); g.lineTo(x, y + r); g.lineTo(x - r, y); g.closePath();
    }
    g.fillStyle = rgba(style.color, 0.3);
    if (style.mark !== "x") g.fill();
    stroke(g, style.color, 2);
  }

  function drawCone(g, tf, pose, view) {
    if (!finite(view.range_m) || !finite(view.half_angle_deg) || !finite(pose.heading)) return;
    const x = tf.x(pose.x), y = tf.y(pose.y), r = view.range_m * tf.s;
    const ha = (view.half_angle_deg * Math.PI) / 180, h = -pose.heading; // screen y is down
    g.beginPath();
    g.moveTo(x, y);
    g.arc(x, y, r, h - ha, h + ha);
    g.closePath();
    fill(g, "rgba(31,111,235,0.10)");
    stroke(g, "rgba(31,111,235,0.35)", 1);
  }

  function drawStar(g, x, y, r) {
    g.beginPath();
    for (let i = 0; i < 10; i++) {
      const a = -Math.PI / 2 + (i * Math.PI) / 5, rr = i % 2 ? r * 0.45 : r;
      g.lineTo(x + rr * Math.cos(a), y + rr * Math.sin(a));
    }
    g.closePath();
    fill(g, "#ffd43b");
    stroke(g, "#7a5c00", 1.2);
  }

  // An arrowhead pointing along the heading (a dot when the heading is unknown).
  function drawBody(g, tf, pose) {
    g.save();
    g.translate(tf.x(pose.x), tf.y(pose.y));
    g.beginPath();
    if (finite(pose.heading)) {
      g.rotate(-pose.heading);
      g.moveTo(11, 0); g.lineTo(-6, 6.5); g.lineTo(-2.5, 0); g.lineTo(-6, -6.5); g.closePath();
    } else {
      g.arc(0, 0, 5, 0, 2 * Math.PI);
    }
    g.fillStyle = "#111827";
    g.strokeStyle = "#fff";
    g.lineWidth = 1.5;
    g.fill();
    g.stroke();
    g.restore();
  }

  // ---- the ears ---------------------------------------------------------------------------
  function drawEnvelope(col, t) {
    const c = col.env, g = c.g, pc = col.p.v.percept, bins = pc.bins | 0, max = col.p.pmax || 1;
    clear(c);
    const L = 40, R = 8, T = 8, B = 20, w = c.W - L - R, h = c.H - T - B;
    g.fillStyle = "#fbfcfd";
    g.fillRect(L, T, w, h);
    g.strokeStyle = "#e5e7eb";
    g.lineWidth = 1;
    g.beginPath();
    for (const f of [0, 0.5, 1]) { const y = Math.round(T + h - f * h) + 0.5; g.moveTo(L, y); g.lineTo(L + w, y); }
    g.stroke();
    g.fillStyle = "#5f6b7a";
    g.font = "10px system-ui, sans-serif";
    g.textAlign = "right";
    g.fillText(fmt(max), L - 4, T + 8);
    g.fillText("0", L - 4, T + h);
    g.textAlign = "left";
    g.fillText("0", L, c.H - 6);
    g.textAlign = "right";
    g.fillText(`bin ${Math.max(0, bins - 1)}`, L + w, c.H - 6);
    g.textAlign = "left";
    if (t < 0 || bins < 1) return;
    [pc.left, pc.right].forEach((arr, s) => {
      g.beginPath();
      let pen = false;
      for (let b = 0; b < bins; b++) {
        const val = at(arr, t * bins + b);
        if (!finite(val)) { pen = false; continue; }
        const x = L + (bins === 1 ? w / 2 : (b / (bins - 1)) * w), y = T + h - clamp(val / max, 0, 1) * h;
        if (pen) g.lineTo(x, y); else g.moveTo(x, y);
        pen = true;
      }
      stroke(g, EAR_COLORS[s], 1.5);
    });
  }

  // The waterfall keeps one image per ear with at most one row per device pixel: a row
  // pools k steps by their maximum, so one-step echoes survive the downscale. The row
  // still filling at the current step is pooled per frame (≤ k·bins values).
  function layoutFall(col) {
    const c = col.fall, pc = col.p.v.percept, n = col.p.n, bins = Math.max(1, pc.bins | 0);
    const k = Math.max(1, Math.ceil(n / Math.max(1, (c.H - FALL_T - FALL_B) * c.dpr)));
    const rows = Math.max(1, Math.ceil(n / k)), max = col.p.pmax || 1;
    const imgs = [pc.left, pc.right].map((arr) => {
      const cv = document.createElement("canvas");
      cv.width = bins;
      cv.height = rows;
      const g = cv.getContext("2d"), im = g.createImageData(bins, rows);
      for (let r = 0; r < rows; r++) poolRow(arr, bins, r * k, Math.min(n, (r + 1) * k), max, im.data, r * bins * 4);
      g.putImageData(im, 0, 0);
      return cv;
    });
    const tmp = document.createElement("canvas");
    tmp.width = bins;
    tmp.height = 1;
    const tg = tmp.getContext("2d");
    col.fallImg = { k, rows, bins, imgs, tmp, tg, row: tg.createImageData(bins, 1) };
  }

  // The max of steps [t0, t1) per bin as a light-to-dark ramp (white = 0, ink = the max).
  function poolRow(arr, bins, t0, t1, max, data, off) {
    const a = arr || [];
    for (let b = 0; b < bins; b++) {
      let m = -Infinity;
      for (let t = t0; t < t1; t++) {
        const x = a[t * bins + b];
        if (finite(x) && x > m) m = x;
      }
      const i = off + b * 4;
      if (m === -Infinity) { data[i + 3] = 0; continue; }
      const u = clamp(m / max, 0, 1);
      data[i] = 255 - u * 244;
      data[i + 1] = 255 - u * 229;
      data[i + 2] = 255 - u * 204;
      data[i + 3] = 255;
    }
  }

  function drawFall(col, t) {
    const c = col.fall, g = c.g, f = col.fallImg, pc = col.p.v.percept, max = col.p.pmax || 1;
    clear(c);
    const gap = 12, pw = (c.W - gap) / 2, ph = c.H - FALL_T - FALL_B, rowH = ph / f.rows;
    g.imageSmoothingEnabled = false;
    g.font = "10px system-ui, sans-serif";
    [pc.left, pc.right].forEach((arr, s) => {
      const x = s * (pw + gap), y = FALL_T;
      g.fillStyle = "#f1f3f5";
      g.fillRect(x, y, pw, ph);
      g.fillStyle = EAR_COLORS[s];
      g.fillText(s ? "right ear" : "left ear", x, y - 5);
      g.fillStyle = "#5f6b7a";
      g.textAlign = "right";
      g.fillText(`bins 0…${f.bins - 1} →`, x + pw, y - 5);
      g.textAlign = "left";
      if (t < 0) return;
      const full = Math.floor((t + 1) / f.k);
      if (full > 0) g.drawImage(f.imgs[s], 0, 0, f.bins, full, x, y, pw, full * rowH);
      let drawn = full;
      if (full * f.k <= t) {
        poolRow(arr, f.bins, full * f.k, t + 1, max, f.row.data, 0);
        f.tg.putImageData(f.row, 0, 0);
        g.drawImage(f.tmp, x, y + full * rowH, pw, rowH);
        drawn += 1;
      }
      const ny = Math.min(y + ph, y + drawn * rowH) + 0.5; // the newest row's lower edge
      g.beginPath();
      g.moveTo(x, ny);
      g.lineTo(x + pw, ny);
      stroke(g, EAR_COLORS[s], 1);
    });
  }

  // ---- the task's other channels (a spectrum): a waterfall each ---------------------------
  function layoutChannels(col) {
    const n = col.p.n;
    col.chans = (col.p.v.channels || []).map((ch, i) => {
      const canvas = col.root.querySelector(`canvas.chan[data-i="${i}"]`);
      const c = fitCanvas(canvas, Math.max(120, Math.floor(canvas.parentNode.clientWidth)), 160);
      const bins = Math.max(1, ch.bins | 0);
      const k = Math.max(1, Math.ceil(n / Math.max(1, (c.H - FALL_T - FALL_B) * c.dpr)));
      const rows = Math.max(1, Math.ceil(n / k));
      let max = 0;
      for (const x of ch.values || []) if (finite(x) && x > max) max = x;
      max = max || 1;
      const img = document.createElement("canvas");
      img.width = bins;
      img.height = rows;
      const ig = img.getContext("2d"), im = ig.createImageData(bins, rows);
      for (let r = 0; r < rows; r++) poolRow(ch.values, bins, r * k, Math.min(n, (r + 1) * k), max, im.data, r * bins * 4);
      ig.putImageData(im, 0, 0);
      const tmp = document.createElement("canvas");
      tmp.width = bins;
      tmp.height = 1;
      const tg = tmp.getContext("2d");
      return { c, ch, k, rows, bins, max, img, tmp, tg, row: tg.createImageData(bins, 1) };
    });
  }

  function drawChannels(col, t) {
    for (const f of col.chans || []) {
      const c = f.c, g = c.g, ph = c.H - FALL_T - FALL_B, rowH = ph / f.rows, y = FALL_T;
      clear(c);
      g.imageSmoothingEnabled = false;
      g.font = "10px system-ui, sans-serif";
      g.fillStyle = "#f1f3f5";
      g.fillRect(0, y, c.W, ph);
      g.fillStyle = "#5f6b7a";
      g.textAlign = "right";
      g.fillText(`bins 0…${f.bins - 1} →`, c.W, y - 5);
      g.textAlign = "left";
      if (t < 0) continue;
      const full = Math.floor((t + 1) / f.k);
      if (full > 0) g.drawImage(f.img, 0, 0, f.bins, full, 0, y, c.W, full * rowH);
      let drawn = full;
      if (full * f.k <= t) {
        poolRow(f.ch.values, f.bins, full * f.k, t + 1, f.max, f.row.data, 0);
        f.tg.putImageData(f.row, 0, 0);
        g.drawImage(f.tmp, 0, y + full * rowH, c.W, rowH);
        drawn += 1;
      }
      const ny = Math.min(y + ph, y + drawn * rowH) + 0.5; // the newest row's lower edge
      g.beginPath();
      g.moveTo(0, ny);
      g.lineTo(c.W, ny);
      stroke(g, "#374151", 1);
    }
  }

  // ---- the step panel ---------------------------------------------------------------------
  function renderPanel(col, t) {
    const p = col.p, v = p.v;
    if (t < 0) {
      col.panel.innerHTML = `<p class="note">This episode has no steps.</p>`;
      return;
    }
    const d = at(v.driver, t);
    const held = state.step > t ? ` <span class="muted">(ended; timeline at ${state.step})</span>` : "";
    col.panel.innerHTML =
      `<div class="step-head"><span class="stepno">step ${t} / ${Math.max(0, p.n - 1)}</span>${held}` +
      `<span class="driver">${swatch(loopColor(v, d))}<b style="color:${loopColor(v, d)}">${esc(loopName(v, d))}</b> drives</span></div>` +
      endBlock(p, t) + loopsTable(v, t, d) + factsList(p, t) + cuesTable(v, t);
  }

  function endBlock(p, t) {
    const v = p.v, e = v.end || {};
    if (t < p.n - 1) return `<div class="end pending">the episode ends after step ${p.n - 1}</div>`;
    const how = [e.terminated && "terminated", e.truncated && "truncated"].filter(Boolean).join(" · ") || "ended";
    const le = e.loop_ending ? ` · loop ${esc(loopName(v, e.loop_ending.loop))} ${esc(e.loop_ending.kind)}` : "";
    return `<div class="end done ${outcomeClass(v.outcome, v.trace)}"><span class="outcome-big">${esc(v.outcome)}</span>` +
      `<span>${how}${le} · total reward ${fmt(e.total_reward)}</span></div>`;
  }

  function loopsTable(v, t, d) {
    // Layer activity is one column per layer, not per loop (PAGE.md): shown in the facts.
    const scores = Array.isArray(v.scores) && v.score_kind !== "layer_activity" ? v.scores : null;
    let best = -1, bestVal = -Infinity;
    if (scores) {
      scores.forEach((arr, i) => {
        const s = at(arr, t);
        if (finite(s) && s > bestVal) { bestVal = s; best = i; }
      });
    }
    const props = v.proposals || [], cmd = v.command || {};
    const rows = (v.loops || []).map((name, i) => {
      const pr = props[i] || {};
      const sc = scores ? `<td class="num${i === best ? " best" : ""}">${fmt(at(scores[i], t))}${i === best ? " ★" : ""}</td>` : "";
      return `<tr class="${i === d ? "drv" : ""}"><td>${swatch(loopColor(v, i))}${esc(name)}</td>` +
        `<td class="num">${fmt(at(pr.linear, t))}</td><td class="num">${fmt(at(pr.angular, t))}</td>${sc}</tr>`;
    });
    rows.push(`<tr class="cmd${d === -1 ? " drv" : ""}"><td>${swatch(FUSED_COLOR)}executed</td>` +
      `<td class="num">${fmt(at(cmd.linear, t))}</td><td class="num">${fmt(at(cmd.angular, t))}</td>${scores ? "<td></td>" : ""}</tr>`);
    const head = scores ? `<th class="num">${esc(SCORE_LABEL[v.score_kind] || "scores")}</th>` : "";
    return `<table class="loops"><thead><tr><th>loop</th><th class="num">linear<br>m/s</th>` +
      `<th class="num">angular<br>rad/s</th>${head}</tr></thead><tbody>${rows.join("")}</tbody></table>`;
  }

  function factsList(p, t) {
    const v = p.v, rules = v.rules || {};
    const ri = at(rules.index, t);
    const rule = ri != null && ri >= 0 && rules.names && rules.names[ri] != null ? rules.names[ri] : "—";
    const life = (p.life.get(t) || [])
      .map((e) => `${swatch(loopColor(v, e.loop))}loop ${esc(loopName(v, e.loop))} ${esc(e.kind)}`).join("<br>") || "—";
    const world = (p.events.get(t) || []).map((e) => eventText(v, e)).join("<br>") || "—";
    const layers = v.score_kind === "layer_activity" && Array.isArray(v.scores)
      ? `<dt>layers</dt><dd>${v.scores.map((arr) => (at(arr, t) ? "■" : "□")).join(" ")} ` +
        `<span class="muted">(top first; ■ active)</span></dd>`
      : "";
    return `<dl class="facts"><dt>rule</dt><dd>${esc(rule)}</dd>${layers}<dt>lifecycle</dt><dd>${life}</dd>` +
      `<dt>reward</dt><dd>${fmt(at(v.reward, t))} <span class="muted">· return so far ${fmt(p.ret[t])}</span></dd>` +
      `<dt>world</dt><dd>${world}</dd></dl>`;
  }

  function eventText(v, e) {
    const s = eventStyle(e.kind);
    let what = "";
    if (e.object != null) {
      const o = v.arena && v.arena.objects ? v.arena.objects[e.object] : null;
      const cls = o && v.arena.classes[o.class] ? v.arena.classes[o.class].name : null;
      what = ` object ${e.object}${cls ? ` (${esc(cls)})` : ""}`;
    }
    const name = e.name ? ` · ${esc(e.name)}` : "";
    return `<span style="color:${s.color}">${s.glyph}</span> <b>${esc(e.kind)}</b>${what}${name}`;
  }

  function cuesTable(v, t) {
    const cues = v.cues || [];
    if (!cues.length) return `<p class="muted">no cues</p>`;
    const rows = cues.map((c) => `<tr><td>${esc(c.name)}</td><td class="num">${fmt(at(c.values, t))}</td>` +
      `<td class="unit">${esc(c.unit || "")}</td></tr>`);
    return `<table class="cues"><thead><tr><th colspan="3">cues</th></tr></thead><tbody>${rows.join("")}</tbody></table>`;
  }

  // ---- drawing a frame --------------------------------------------------------------------
  function draw() {
    for (const col of state.cols) {
      if (!col.p) continue;
      const t = localStep(col.p);
      drawArena(col, t);
      if (col.p.v.percept) {
        drawEnvelope(col, t);
        drawFall(col, t);
      }
      drawChannels(col, t);
      renderPanel(col, t);
    }
    $("#slider").value = String(state.step);
    $("#counter").textContent = `step ${state.step} / ${Math.max(0, state.maxLen - 1)}`;
  }

  function setStep(t) {
    state.step = clamp(Math.round(t) || 0, 0, Math.max(0, state.maxLen - 1));
    draw();
  }

  // ---- timeline ---------------------------------------------------------------------------
  // One strip per trace under the slider, coloured by the driving loop at each step.
  function drawRibbon() {
    const track = $("#track"), shown = state.views.filter((r) => r.p);
    const W = Math.max(1, track.clientWidth), rowH = 4;
    const c = fitCanvas($("#ribbon"), W, Math.max(1, shown.length * (rowH + 1)));
    const inner = W - THUMB, N = state.maxLen;
    if (N < 1 || inner < 1) return;
    shown.forEach((r, row) => {
      let run = null, x0 = 0;
      const flush = (x) => {
        if (run) { c.g.fillStyle = run; c.g.fillRect(THUMB / 2 + x0, row * (rowH + 1), x - x0, rowH); }
      };
      for (let x = 0; x <= inner; x++) {
        const t = Math.round((x / inner) * (N - 1));
        const color = t < r.p.n && x < inner ? loopColor(r.p.v, at(r.p.v.driver, t)) : null;
        if (color !== run) { flush(x); run = color; x0 = x; }
      }
      flush(inner);
    });
  }

  function updateDiff() {
    const box = $("#diff"), tick = $("#diff-tick"), go = $("#diff-go");
    const [a, b] = state.views;
    const both = a && b && a.p && b.p;
    box.hidden = !both;
    tick.hidden = !both || state.diff == null;
    if (!both) return;
    const names = `${state.page.traces[0].name} vs ${state.page.traces[1].name}`;
    box.title = names;
    go.hidden = state.diff == null;
    if (state.diff == null) {
      $("#diff-text").textContent = a.p.v.seed === b.p.v.seed
        ? "decisions agree at every shared step"
        : `decisions agree at every shared step (different seeds: ${a.p.v.seed} and ${b.p.v.seed})`;
      return;
    }
    // Side by side only means something on the same seeds: say so when they are not.
    const seeds = a.p.v.seed === b.p.v.seed ? "" : ` (different seeds: ${a.p.v.seed} and ${b.p.v.seed})`;
    $("#diff-text").textContent = `decisions first differ at step ${state.diff}${seeds}`;
    const f = state.maxLen > 1 ? state.diff / (state.maxLen - 1) : 0;
    tick.style.left = `calc(${THUMB / 2}px + (100% - ${THUMB}px) * ${f})`;
    tick.title = `decisions first differ at step ${state.diff}`;
  }

  function play() {
    if (state.maxLen < 2) return;
    if (state.step >= state.maxLen - 1) setStep(0);
    state.playing = true;
    state.last = performance.now();
    state.carry = 0;
    $("#play").textContent = "❚❚";
    requestAnimationFrame(tick);
  }

  function pause() {
    state.playing = false;
    $("#play").textContent = "▶";
  }

  const toggle = () => (state.playing ? pause() : play());

  // Advances by elapsed time × rate, so playback speed does not depend on the frame rate.
  function tick(now) {
    if (!state.playing) return;
    state.carry += ((now - state.last) / 1000) * BASE_RATE * state.speed;
    state.last = now;
    const adv = Math.floor(state.carry);
    if (adv > 0) {
      state.carry -= adv;
      setStep(state.step + adv);
      if (state.step >= state.maxLen - 1) { pause(); return; }
    }
    requestAnimationFrame(tick);
  }

  function stepBy(dt) {
    pause();
    setStep(state.step + dt);
  }

  function setupTimeline() {
    const button = (id, fn) => $(id).addEventListener("click", (e) => {
      fn();
      if (e.detail > 0) e.currentTarget.blur(); // after a mouse click, keys go to the page again
    });
    button("#play", toggle);
    button("#back", () => stepBy(-1));
    button("#fwd", () => stepBy(1));
    button("#diff-go", () => { if (state.diff != null) { pause(); setStep(state.diff); } });
    $("#slider").addEventListener("input", (e) => { pause(); setStep(Number(e.target.value)); });
    $("#speed").addEventListener("change", (e) => { e.target.blur(); state.speed = Number(e.target.value) || 1; });
    document.addEventListener("keydown", onKey);
    let pending = false;
    window.addEventListener("resize", () => {
      if (pending) return;
      pending = true;
      requestAnimationFrame(() => { pending = false; layoutAll(); draw(); });
    });
  }

  function onKey(e) {
    const tag = e.target && e.target.tagName;
    if (e.altKey || e.ctrlKey || e.metaKey || tag === "SELECT" || tag === "TEXTAREA") return;
    if (tag === "INPUT" && e.target.type !== "range") return;
    if (tag === "BUTTON" && (e.key === " " || e.key === "Enter")) return; // the button's own click
    const big = e.shiftKey ? 10 : 1;
    switch (e.key) {
      case " ": toggle(); break;
      case "ArrowLeft": stepBy(-big); break;
      case "ArrowRight": stepBy(big); break;
      case "Home": stepBy(-Infinity); break;
      case "End": pause(); setStep(state.maxLen - 1); break;
      default: return;
    }
    e.preventDefault();
  }

  // ---- the hook's accessors (PAGE.md) -----------------------------------------------------
  Object.defineProperties(hook, {
    length: { enumerable: true, get: () => (firstP() ? firstP().n : 0) },
    episode: { enumerable: true, get: () => state.episode },
    step: { enumerable: true, get: () => state.step },
  });
  hook.goto = (t) => {
    pause();
    const n = firstP() ? firstP().n : 0;
    const x = Number(t);
    setStep(clamp(Number.isNaN(x) ? 0 : x, 0, Math.max(0, n - 1)));
    return state.step;
  };
  hook.select = (k) => showEpisode(Number(k));
  hook.driver = () => {
    const p = firstP();
    if (!p || p.n === 0) return null;
    const d = at(p.v.driver, localStep(p));
    return d == null ? null : loopName(p.v, d);
  };
  hook.pose = () => {
    const p = firstP();
    if (!p) return null;
    if (p.n === 0) return p.v.start ? { x: p.v.start.x, y: p.v.start.y, heading: p.v.start.heading } : null;
    const t = localStep(p);
    return { x: at(p.v.x, t), y: at(p.v.y, t), heading: at(p.v.heading, t) };
  };
  hook.cues = () => {
    const p = firstP(), out = {};
    if (!p || p.n === 0) return out;
    const t = localStep(p);
    for (const c of p.v.cues || []) out[c.name] = at(c.values, t);
    return out;
  };
  hook.outcome = () => (firstP() ? firstP().v.outcome : null);
  hook.firstDifference = () => state.diff;

  // ---- start ------------------------------------------------------------------------------
  async function init() {
    const inline = readInline();
    state.served = inline === null;
    state.page = state.served ? await fetchJSON("index.json") : inline;
    const page = state.page;
    page.traces = page.traces || [];
    if (page.format !== FORMAT) state.warning = `This page reads ${FORMAT}; the data says ${page.format}.`;
    problem(state.warning);
    const warnings = $("#warnings");
    warnings.innerHTML = (page.warnings || []).map((w) => `<p>⚠ ${esc(w)}</p>`).join("");
    warnings.hidden = !(page.warnings || []).length;
    hook.warnings = (page.warnings || []).slice();
    if (page.title) {
      document.title = page.title;
      $("#title").textContent = page.title;
    }
    setupPickers();
    setupTimeline();
    const eps = (page.traces[0] && page.traces[0].episodes) || [];
    const first = eps.find((e) => e.episode === page.selected && available(e)) || eps.find(available);
    if (!first) {
      syncPicker();
      $("#columns").innerHTML = `<p class="note">No episode of this page can be shown.</p>`;
      layoutAll();
      draw();
      markReady();
      return;
    }
    await showEpisode(first.episode);
  }

  function start() {
    init().catch((err) => {
      problem(`The viewer could not start: ${err.message || err}`);
      throw err; // recorded by the unhandledrejection listener
    });
  }

  if (document.readyState === "loading") document.addEventListener("DOMContentLoaded", start);
  else start();
})();
