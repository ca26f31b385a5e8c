// cmommt replay page: draws a saved run on a canvas, step by step.
//
// The data (see cmommt.viz.replay.replay_data) is embedded in the page as JSON; nothing
// is fetched.  State is mirrored into the DOM (#step, body[data-step], data-playing) and
// exposed as window.cmommtReplay so tests and curious users can drive the page.
(function () {
  "use strict";

  const D = JSON.parse(document.getElementById("replay-data").textContent);
  const T = D.steps, nR = D.n_robots, nT = D.n_targets;
  const BASE_RATE = 10;  // steps per second at 1x
  const COLORS = ["#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd",
                  "#8c564b", "#e377c2", "#7f7f7f", "#bcbd22", "#17becf"];  // tab10
  const OBSERVED = "#262626";

  const $ = (id) => document.getElementById(id);
  const scene = $("scene"), metric = $("metric");
  const ui = {
    play: $("play"), slider: $("slider"), speed: $("speed"), ranges: $("show-ranges"),
    trails: $("show-trails"), trail: $("trail"), full: $("full-area"),
  };

  const state = { step: 0, playing: false, lastTime: null, carry: 0 };

  // ---------------------------------------------------------------- geometry
  const rx = (t, i) => D.robots[2 * (t * nR + i)];
  const ry = (t, i) => D.robots[2 * (t * nR + i) + 1];
  const tx = (t, j) => D.targets[2 * (t * nT + j)];
  const ty = (t, j) => D.targets[2 * (t * nT + j) + 1];
  const observed = (t, j) => D.observed[t].charCodeAt(j) === 49;  // "1"

  // Square views in world units: the whole work area, or fitted to the run with room
  // for the R3 circles (as the static figure and the animations do).
  function fittedView() {
    let lo = [Infinity, Infinity], hi = [-Infinity, -Infinity];
    for (const arr of [D.robots, D.targets]) {
      for (let k = 0; k < arr.length; k += 2) {
        lo = [Math.min(lo[0], arr[k]), Math.min(lo[1], arr[k + 1])];
        hi = [Math.max(hi[0], arr[k]), Math.max(hi[1], arr[k + 1])];
      }
    }
    const pad = D.communication_range, lim = 1.05 * D.work_radius;
    for (let a = 0; a < 2; a++) {
      lo[a] = Math.max(lo[a] - pad, -lim);
      hi[a] = Math.min(hi[a] + pad, lim);
    }
    const half = Math.max(0.5 * Math.max(hi[0] - lo[0], hi[1] - lo[1]), 1);
    return { cx: 0.5 * (lo[0] + hi[0]), cy: 0.5 * (lo[1] + hi[1]), half: half };
  }
  const VIEWS = { fit: fittedView(), full: { cx: 0, cy: 0, half: 1.05 * D.work_radius } };

  function setupCanvas(c) {
    // Draw in device pixels so lines stay sharp on high-DPI screens.
    const dpr = window.devicePixelRatio || 1;
    const w = c.clientWidth || c.width, h = c.clientHeight || c.height;
    c.width = Math.round(w * dpr);
    c.height = Math.round(h * dpr);
    return dpr;
  }

  let dpr = 1;
  function transform() {
    const v = ui.full.checked ? VIEWS.full : VIEWS.fit;
    const s = scene.width / (2 * v.half);
    return {
      s: s,
      x: (x) => (x - v.cx) * s + 0.5 * scene.width,
      y: (y) => 0.5 * scene.height - (y - v.cy) * s,  // world y points up
    };
  }

  // ---------------------------------------------------------------- drawing
  // A view that leaves part of the work area outside says so on the canvas.
  function cropped() {
    if (ui.full.checked) return false;
    const v = VIEWS.fit, R = D.work_radius;
    return Math.abs(v.cx) + R > v.half || Math.abs(v.cy) + R > v.half;
  }

  // Scale bar: a round length (1, 2 or 5 x 10^k) near a fifth of the view's width.
  function drawScaleBar(g, m) {
    const target = scene.width / m.s / 5, k = Math.pow(10, Math.floor(Math.log10(target)));
    const len = [5, 2, 1].map((f) => f * k).find((l) => l <= target) || k;
    const x0 = 12 * dpr, y0 = scene.height - 14 * dpr, x1 = x0 + len * m.s;
    g.strokeStyle = "#000"; g.lineWidth = 2 * dpr; g.setLineDash([]);
    g.beginPath();
    g.moveTo(x0, y0 - 4 * dpr); g.lineTo(x0, y0); g.lineTo(x1, y0); g.lineTo(x1, y0 - 4 * dpr);
    g.stroke();
    g.fillStyle = "#000";
    g.font = (11 * dpr) + "px system-ui, sans-serif";
    g.fillText(len + " " + D.length_unit, x0, y0 - 6 * dpr);
  }

  function drawScene(t) {
    const g = scene.getContext("2d"), m = transform();
    g.setTransform(1, 0, 0, 1, 0, 0);
    g.fillStyle = "#fff";
    g.fillRect(0, 0, scene.width, scene.height);

    g.strokeStyle = "#000";
    g.lineWidth = 1.5 * dpr;
    g.setLineDash([]);
    g.beginPath();
    g.arc(m.x(0), m.y(0), D.work_radius * m.s, 0, 2 * Math.PI);
    g.stroke();

    if (ui.trails.checked) {
      const n = Math.max(1, parseInt(ui.trail.value, 10) || 1), t0 = Math.max(0, t - n);
      const path = (px, py, k) => {
        g.beginPath();
        g.moveTo(m.x(px(t0, k)), m.y(py(t0, k)));
        for (let s = t0 + 1; s <= t; s++) g.lineTo(m.x(px(s, k)), m.y(py(s, k)));
        g.stroke();
      };
      g.setLineDash([4 * dpr, 3 * dpr]);
      g.strokeStyle = "#8c8c8c";
      g.lineWidth = 0.8 * dpr;
      for (let j = 0; j < nT; j++) path(tx, ty, j);
      g.setLineDash([]);
      g.lineWidth = 1.6 * dpr;
      for (let i = 0; i < nR; i++) {
        g.strokeStyle = COLORS[i % 10];
        path(rx, ry, i);
      }
    }

    if (ui.ranges.checked) {
      const rings = [[D.observation_range, []], [D.sensing_range, [6, 4]],
                     [D.communication_range, [1.5, 3]]];
      g.lineWidth = 1 * dpr;
      for (let i = 0; i < nR; i++) {
        g.strokeStyle = COLORS[i % 10];
        for (const [r, dash] of rings) {
          g.setLineDash(dash.map((d) => d * dpr));
          g.beginPath();
          g.arc(m.x(rx(t, i)), m.y(ry(t, i)), r * m.s, 0, 2 * Math.PI);
          g.stroke();
        }
      }
      g.setLineDash([]);
    }

    g.lineWidth = 1 * dpr;
    g.strokeStyle = OBSERVED;
    const tr = 3.5 * dpr;
    for (let j = 0; j < nT; j++) {
      g.beginPath();
      g.arc(m.x(tx(t, j)), m.y(ty(t, j)), tr, 0, 2 * Math.PI);
      g.fillStyle = observed(t, j) ? OBSERVED : "#fff";
      g.fill();
      g.stroke();
    }

    // Robots last, on top of everything: a diamond in the robot's colour.
    const d = 7 * dpr;
    for (let i = 0; i < nR; i++) {
      const x = m.x(rx(t, i)), y = m.y(ry(t, i));
      g.beginPath();
      g.moveTo(x, y - d); g.lineTo(x + d, y); g.lineTo(x, y + d); g.lineTo(x - d, y);
      g.closePath();
      g.fillStyle = COLORS[i % 10];
      g.fill();
      g.strokeStyle = "#000";
      g.lineWidth = 1 * dpr;
      g.stroke();
    }

    drawScaleBar(g, m);
    if (cropped()) {
      g.fillStyle = "#666";
      g.font = (11 * dpr) + "px system-ui, sans-serif";
      g.fillText("view cropped to the run; the work area extends beyond it " +
                 "(tick \u201cwhole work area\u201d)", 8 * dpr, 16 * dpr);
    }
  }

  const PAD = { l: 34, r: 10, t: 10, b: 20 };
  function metricX(t) {
    const w = metric.width / dpr - PAD.l - PAD.r;
    return PAD.l + (T > 0 ? t / T : 0) * w;
  }
  function drawMetric(t) {
    const g = metric.getContext("2d");
    const W = metric.width / dpr, H = metric.height / dpr, h = H - PAD.t - PAD.b;
    g.setTransform(dpr, 0, 0, dpr, 0, 0);
    g.fillStyle = "#fff";
    g.fillRect(0, 0, W, H);
    const y = (v) => PAD.t + (1 - v) * h;
    g.font = "10px system-ui, sans-serif";
    g.fillStyle = "#666";
    g.strokeStyle = "#e5e5e5";
    g.lineWidth = 1;
    for (const v of [0, 0.25, 0.5, 0.75, 1]) {
      g.beginPath(); g.moveTo(PAD.l, y(v)); g.lineTo(W - PAD.r, y(v)); g.stroke();
      g.fillText(v.toFixed(2), 4, y(v) + 3);
    }
    g.fillText("step 0", PAD.l, H - 5);
    g.fillText(String(T), W - PAD.r - 6 * String(T).length, H - 5);
    const line = (vals, color, width, upto) => {
      g.strokeStyle = color; g.lineWidth = width;
      g.beginPath();
      let started = false;
      for (let s = 1; s <= upto; s++) {
        const px = metricX(s), py = y(vals[s]);
        if (!started) { g.moveTo(px, py); started = true; } else g.lineTo(px, py);
      }
      g.stroke();
    };
    line(D.fraction_observed, "#bbb", 1, T);
    line(D.running_a_metric, "#cfe0ef", 2, T);          // the whole run, faint
    line(D.running_a_metric, COLORS[0], 2, t);          // up to the current step
    g.strokeStyle = "#d62728"; g.lineWidth = 1;
    g.beginPath(); g.moveTo(metricX(t), PAD.t); g.lineTo(metricX(t), PAD.t + h); g.stroke();
  }

  // ---------------------------------------------------------------- state
  function render() {
    const t = state.step;
    drawScene(t);
    drawMetric(t);
    let n = 0;
    for (let j = 0; j < nT; j++) if (observed(t, j)) n++;
    $("step").textContent = String(t);
    $("time").textContent = String(+(t * D.dt).toFixed(3));
    $("observed").textContent = String(n);
    $("ametric").textContent = t > 0 ? D.running_a_metric[t].toFixed(3) : "-";
    if (D.roles) {
      const r = D.roles[Math.min(t, T - 1)];
      $("roles").textContent = r.map((s, i) => "robot " + i + ": " + (s || "-")).join(" \u00b7 ");
    }
    ui.slider.value = String(t);
    document.body.dataset.step = String(t);
    document.body.dataset.playing = String(state.playing);
    ui.play.textContent = state.playing ? "Pause" : "Play";
  }

  function setStep(t) {
    state.step = Math.max(0, Math.min(T, Math.round(t)));
    render();
  }

  function tick(now) {
    if (!state.playing) return;
    if (state.lastTime !== null) {
      state.carry += (now - state.lastTime) / 1000 * BASE_RATE * parseFloat(ui.speed.value);
      const whole = Math.floor(state.carry);
      if (whole > 0) {
        state.carry -= whole;
        state.step = Math.min(T, state.step + whole);
        if (state.step >= T) state.playing = false;
        render();
      }
    }
    state.lastTime = now;
    if (state.playing) requestAnimationFrame(tick);
  }

  function play() {
    if (state.playing) return;
    if (state.step >= T) state.step = 0;  // replay from the start
    state.playing = true;
    state.lastTime = null;
    state.carry = 0;
    render();
    requestAnimationFrame(tick);
  }
  function pause() {
    state.playing = false;
    render();
  }

  // ---------------------------------------------------------------- wiring
  ui.play.addEventListener("click", () => (state.playing ? pause() : play()));
  ui.slider.addEventListener("input", () => setStep(parseInt(ui.slider.value, 10)));
  for (const el of [ui.ranges, ui.trails, ui.trail, ui.full, ui.speed]) {
    el.addEventListener("input", render);
    el.addEventListener("change", render);
  }
  metric.addEventListener("click", (ev) => {
    const rect = metric.getBoundingClientRect();
    const w = rect.width - PAD.l - PAD.r;
    setStep(((ev.clientX - rect.left - PAD.l) / w) * T);
  });
  document.addEventListener("keydown", (ev) => {
    if (ev.target instanceof HTMLInputElement || ev.target instanceof HTMLSelectElement) return;
    if (ev.key === " ") { ev.preventDefault(); state.playing ? pause() : play(); }
    else if (ev.key === "ArrowRight") setStep(state.step + 1);
    else if (ev.key === "ArrowLeft") setStep(state.step - 1);
  });

  $("title").textContent = D.title;
  $("subtitle").textContent = D.subtitle;
  $("steps").textContent = String(T);
  $("n-targets").textContent = String(nT);
  $("ametric-final").textContent = D.a_metric.toFixed(3);
  ui.full.checked = D.full_area !== false;
  ui.slider.max = String(T);
  document.body.dataset.steps = String(T);
  dpr = setupCanvas(scene);
  setupCanvas(metric);

  window.cmommtReplay = {
    data: D, state: state, setStep: setStep, play: play, pause: pause, render: render,
    colors: COLORS,
    // World coordinates -> canvas backing-store pixels (what getImageData indexes).
    worldToPixel: (x, y) => { const m = transform(); return [m.x(x), m.y(y)]; },
  };
  render();
  document.body.dataset.ready = "true";
})();
