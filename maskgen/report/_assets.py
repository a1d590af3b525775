"""The report page's style sheet and script, inlined into every report (no network).

The script has three jobs: zoom the mask pictures (true scale is 1 CSS millimetre per
mm, exact on paper printed at 100 %), draw the 3D view, and draw its colour bar.  The
3D view is a canvas-2D renderer: vertices rotated by the drag angles (orthographic),
faces sorted back to front (painter's algorithm), each filled with the mean colour of
its vertices times a two-sided Lambert shade.  ``window.maskgenReport`` records how
many faces the last frame drew, for tests.
"""

CSS = """
:root { --ink: #1a1a1a; --muted: #5b5b5b; --rule: #d8d8d8; --warn: #8a4b00; --warnbg: #fff4e0; }
* { box-sizing: border-box; }
body { font: 15px/1.45 system-ui, -apple-system, "Segoe UI", "DejaVu Sans", sans-serif; color: var(--ink);
       margin: 0 auto; padding: 1.2rem 1.5rem 3rem; max-width: 1100px; }
h1 { font-size: 1.5rem; margin: 0 0 .3rem; }
h2 { font-size: 1.15rem; margin: 2rem 0 .6rem; border-bottom: 1px solid var(--rule); padding-bottom: .2rem; }
h3 { font-size: 1rem; margin: 1rem 0 .4rem; }
.sub { color: var(--muted); margin: 0 0 1rem; }
ul.summary { margin: .4rem 0 0; padding-left: 1.2rem; }
.warnings { background: var(--warnbg); border-left: 4px solid var(--warn); padding: .5rem 1rem; margin: 1rem 0; }
.warnings h2 { border: 0; margin: .2rem 0; color: var(--warn); }
.ok { color: #1d6b2f; }
.pictures { display: flex; flex-wrap: wrap; gap: 1.2rem; align-items: flex-start; }
figure { margin: 0; max-width: 100%; }
figcaption { color: var(--muted); font-size: .85rem; max-width: 46rem; }
.zoombar { margin: .3rem 0 .6rem; font-size: .85rem; }
.zoombar button { font: inherit; margin-right: .3rem; padding: .1rem .5rem; border: 1px solid #aaa;
                  background: #f6f6f6; border-radius: 3px; cursor: pointer; }
.zoombar button[aria-pressed="true"] { background: #1a1a1a; color: #fff; }
.scaled { overflow: auto; max-width: 100%; max-height: 80vh; border: 1px solid var(--rule); background: #fff;
          display: inline-block; vertical-align: top; }
.scaled img { image-rendering: pixelated; display: block; }
.scaled svg { display: block; }
svg.scalebar { display: block; margin-top: .2rem; }
.viewer { display: flex; gap: 1rem; align-items: stretch; flex-wrap: wrap; }
#view3d { width: min(100%, 760px); height: 500px; border: 1px solid var(--rule); cursor: grab;
          touch-action: none; background: #fff; }
#view3d:active { cursor: grabbing; }
.colourbar { display: flex; gap: .4rem; align-items: stretch; font-size: .8rem; }
.colourbar canvas { width: 22px; height: 300px; border: 1px solid #999; }
.colourbar .ticks { position: relative; width: 6.5rem; height: 300px; }
.colourbar .ticks span { position: absolute; left: 0; transform: translateY(-50%); white-space: nowrap; }
.viewctl { font-size: .85rem; margin: .4rem 0; }
.viewctl label { margin-right: 1rem; }
.plots { display: flex; flex-wrap: wrap; gap: 1rem; }
svg.plot { font: 11px system-ui, "DejaVu Sans", sans-serif; background: #fff; }
svg.plot .pt { font-size: 12px; font-weight: 600; }
svg.plot .grid { stroke: #e6e6e6; }
table { border-collapse: collapse; font-size: .88rem; margin: .3rem 0 1rem; }
th, td { text-align: left; padding: .15rem .8rem .15rem 0; border-bottom: 1px solid #eee; vertical-align: top; }
th { color: var(--muted); font-weight: 500; }
td.num { font-variant-numeric: tabular-nums; }
code, .mono { font-family: ui-monospace, "DejaVu Sans Mono", monospace; font-size: .85rem; }
.bad { color: #a40000; font-weight: 600; }
@media print { .zoombar, .viewctl { display: none; } .scaled { overflow: visible; border: 0; } }
"""

JS = r"""
(function () {
  "use strict";
  var state = { drawnFaces: 0, frames: 0, error: null };
  window.maskgenReport = state;

  // ---- true-scale pictures: widths are set in CSS millimetres times the zoom ----
  Array.prototype.forEach.call(document.querySelectorAll(".zoomgroup"), function (group) {
    var items = group.querySelectorAll("[data-width-mm]");
    function apply(z) {
      Array.prototype.forEach.call(items, function (el) {
        var w = parseFloat(el.getAttribute("data-width-mm")), h = parseFloat(el.getAttribute("data-height-mm"));
        if (z === "fit") { el.style.width = "100%"; el.style.height = "auto"; }
        else { el.style.width = (w * z) + "mm"; el.style.height = (h * z) + "mm"; }
      });
      Array.prototype.forEach.call(group.querySelectorAll(".zoombar button"), function (b) {
        b.setAttribute("aria-pressed", String(b.getAttribute("data-zoom") === String(z)));
      });
    }
    Array.prototype.forEach.call(group.querySelectorAll(".zoombar button"), function (b) {
      b.addEventListener("click", function () {
        var z = b.getAttribute("data-zoom");
        apply(z === "fit" ? "fit" : parseFloat(z));
      });
    });
    apply(1);
  });

  var holder = document.getElementById("shape-data");
  if (!holder) { return; }
  try {
    var data = JSON.parse(holder.textContent);
    var P = decode(data.x, Float32Array), F = decode(data.faces, Uint32Array), K = decode(data.gauss, Float32Array);
    var canvas = document.getElementById("view3d"), ctx = canvas.getContext("2d");
    var nv = P.length / 3, nf = F.length / 3;
    var centre = [0, 0, 0], lo = [Infinity, Infinity, Infinity], hi = [-Infinity, -Infinity, -Infinity];
    for (var i = 0; i < nv; i++) {
      for (var a = 0; a < 3; a++) { var v = P[3 * i + a]; if (v < lo[a]) lo[a] = v; if (v > hi[a]) hi[a] = v; }
    }
    for (a = 0; a < 3; a++) centre[a] = 0.5 * (lo[a] + hi[a]);
    var radius = 1e-9;
    for (i = 0; i < nv; i++) {
      var dx = P[3 * i] - centre[0], dy = P[3 * i + 1] - centre[1], dz = P[3 * i + 2] - centre[2];
      radius = Math.max(radius, Math.sqrt(dx * dx + dy * dy + dz * dz));
    }
    var view = { yaw: -0.65, pitch: -1.0, zoom: 1.0 }, mode = "gauss";
    var colours = new Float32Array(3 * nv);
    var Q = new Float32Array(3 * nv), depth = new Float32Array(nf), order = new Uint32Array(nf);
    var DIVERGING = [[0.0, 49, 54, 149], [0.25, 116, 173, 209], [0.5, 236, 236, 236], [0.75, 244, 109, 67], [1.0, 165, 0, 38]];
    var SEQUENTIAL = [[0.0, 68, 1, 84], [0.25, 59, 82, 139], [0.5, 33, 145, 140], [0.75, 94, 201, 98], [1.0, 253, 231, 37]];

    function decode(text, Type) {
      var bin = atob(text), bytes = new Uint8Array(bin.length);
      for (var k = 0; k < bin.length; k++) bytes[k] = bin.charCodeAt(k);
      return new Type(bytes.buffer);
    }
    function lookup(map, t) {
      t = Math.min(1, Math.max(0, t));
      for (var k = 1; k < map.length; k++) {
        if (t <= map[k][0]) {
          var s = (t - map[k - 1][0]) / (map[k][0] - map[k - 1][0]);
          return [map[k - 1][1] + s * (map[k][1] - map[k - 1][1]), map[k - 1][2] + s * (map[k][2] - map[k - 1][2]),
                  map[k - 1][3] + s * (map[k][3] - map[k - 1][3])];
        }
      }
      return map[map.length - 1].slice(1);
    }
    function fmt(v) {
      if (v === 0) return "0";
      var m = Math.abs(v);
      return (m >= 1e4 || m < 1e-2) ? v.toExponential(2) : v.toPrecision(3);
    }
    function setMode(m) {
      mode = m;
      var map = m === "gauss" ? DIVERGING : SEQUENTIAL, lim = data.gaussLimit;
      for (var k = 0; k < nv; k++) {
        var t = m === "gauss" ? 0.5 + 0.5 * K[k] / lim : (P[3 * k + 2] - lo[2]) / Math.max(hi[2] - lo[2], 1e-12);
        var c = lookup(map, t);
        colours[3 * k] = c[0]; colours[3 * k + 1] = c[1]; colours[3 * k + 2] = c[2];
      }
      drawBar(map, m === "gauss" ? [-lim, 0, lim] : [lo[2], 0.5 * (lo[2] + hi[2]), hi[2]],
              m === "gauss" ? data.gaussLabel : "height z (mm)");
      draw();
    }
    function drawBar(map, values, label) {
      var bar = document.getElementById("colourbar"), bctx = bar.getContext("2d");
      bar.width = 22; bar.height = 300;
      for (var y = 0; y < 300; y++) {
        var c = lookup(map, 1 - y / 299);
        bctx.fillStyle = "rgb(" + (c[0] | 0) + "," + (c[1] | 0) + "," + (c[2] | 0) + ")";
        bctx.fillRect(0, y, 22, 1);
      }
      var ticks = document.getElementById("colourticks");
      ticks.innerHTML = "";
      [[0, values[2]], [50, values[1]], [100, values[0]]].forEach(function (pair) {
        var s = document.createElement("span");
        s.style.top = pair[0] + "%";
        s.textContent = (pair[0] === 0 && mode === "gauss" ? "\u2265 " : pair[0] === 100 && mode === "gauss" ? "\u2264 " : "") + fmt(pair[1]);
        ticks.appendChild(s);
      });
      document.getElementById("colourlabel").textContent = label;
    }
    function draw() {
      var dpr = window.devicePixelRatio || 1;
      var W = Math.max(1, Math.round(canvas.clientWidth * dpr)), H = Math.max(1, Math.round(canvas.clientHeight * dpr));
      if (canvas.width !== W || canvas.height !== H) { canvas.width = W; canvas.height = H; }
      var cy = Math.cos(view.yaw), sy = Math.sin(view.yaw), cp = Math.cos(view.pitch), sp = Math.sin(view.pitch);
      var scale = view.zoom * 0.46 * Math.min(W, H) / radius;
      for (var k = 0; k < nv; k++) {
        var x = P[3 * k] - centre[0], y = P[3 * k + 1] - centre[1], z = P[3 * k + 2] - centre[2];
        var x1 = cy * x - sy * y, y1 = sy * x + cy * y;           // about z (the sheet normal)
        var y2 = cp * y1 - sp * z, z2 = sp * y1 + cp * z;          // then tilt about the screen x axis
        Q[3 * k] = W / 2 + scale * x1; Q[3 * k + 1] = H / 2 - scale * y2; Q[3 * k + 2] = z2;
      }
      for (k = 0; k < nf; k++) {
        depth[k] = Q[3 * F[3 * k] + 2] + Q[3 * F[3 * k + 1] + 2] + Q[3 * F[3 * k + 2] + 2];
        order[k] = k;
      }
      var sorted = Array.prototype.slice.call(order).sort(function (p, q) { return depth[p] - depth[q]; });
      ctx.fillStyle = "#ffffff";
      ctx.fillRect(0, 0, W, H);
      ctx.lineJoin = "round";
      ctx.lineWidth = 0.7 * dpr;
      var L = [0.35, 0.45, 0.82], drawn = 0;
      for (var s = 0; s < nf; s++) {
        var f = sorted[s], i0 = F[3 * f], i1 = F[3 * f + 1], i2 = F[3 * f + 2];
        var ax = Q[3 * i1] - Q[3 * i0], ay = -(Q[3 * i1 + 1] - Q[3 * i0 + 1]), az = (Q[3 * i1 + 2] - Q[3 * i0 + 2]) * scale;
        var bx = Q[3 * i2] - Q[3 * i0], by = -(Q[3 * i2 + 1] - Q[3 * i0 + 1]), bz = (Q[3 * i2 + 2] - Q[3 * i0 + 2]) * scale;
        var nx = ay * bz - az * by, ny = az * bx - ax * bz, nz = ax * by - ay * bx;
        var nn = Math.sqrt(nx * nx + ny * ny + nz * nz) || 1;
        var shade = 0.38 + 0.62 * Math.abs((nx * L[0] + ny * L[1] + nz * L[2]) / nn);
        var r = shade * (colours[3 * i0] + colours[3 * i1] + colours[3 * i2]) / 3;
        var g = shade * (colours[3 * i0 + 1] + colours[3 * i1 + 1] + colours[3 * i2 + 1]) / 3;
        var b = shade * (colours[3 * i0 + 2] + colours[3 * i1 + 2] + colours[3 * i2 + 2]) / 3;
        var style = "rgb(" + (r | 0) + "," + (g | 0) + "," + (b | 0) + ")";
        ctx.fillStyle = style; ctx.strokeStyle = style;
        ctx.beginPath();
        ctx.moveTo(Q[3 * i0], Q[3 * i0 + 1]); ctx.lineTo(Q[3 * i1], Q[3 * i1 + 1]); ctx.lineTo(Q[3 * i2], Q[3 * i2 + 1]);
        ctx.closePath(); ctx.fill(); ctx.stroke();
        drawn++;
      }
      axes(cy, sy, cp, sp, dpr, H);
      state.drawnFaces = drawn;
      state.frames++;
    }
    function axes(cy, sy, cp, sp, dpr, H) {   // the x, y, z triad, bottom left
      var o = [46 * dpr, H - 46 * dpr], len = 30 * dpr, names = ["x", "y", "z"], cols = ["#c0392b", "#27ae60", "#2c3e91"];
      ctx.font = (12 * dpr) + "px sans-serif"; ctx.lineWidth = 2 * dpr;
      [[1, 0, 0], [0, 1, 0], [0, 0, 1]].forEach(function (e, k) {
        var x1 = cy * e[0] - sy * e[1], y1 = sy * e[0] + cy * e[1], y2 = cp * y1 - sp * e[2];
        ctx.strokeStyle = cols[k]; ctx.fillStyle = cols[k];
        ctx.beginPath(); ctx.moveTo(o[0], o[1]); ctx.lineTo(o[0] + len * x1, o[1] - len * y2); ctx.stroke();
        ctx.fillText(names[k], o[0] + 1.25 * len * x1 - 4 * dpr, o[1] - 1.25 * len * y2 + 4 * dpr);
      });
    }
    var drag = null, pending = false;
    function redraw() { if (!pending) { pending = true; requestAnimationFrame(function () { pending = false; draw(); }); } }
    canvas.addEventListener("pointerdown", function (e) { drag = [e.clientX, e.clientY]; canvas.setPointerCapture(e.pointerId); });
    canvas.addEventListener("pointermove", function (e) {
      if (!drag) return;
      view.yaw += 0.01 * (e.clientX - drag[0]);
      view.pitch = Math.max(-Math.PI, Math.min(Math.PI, view.pitch + 0.01 * (e.clientY - drag[1])));
      drag = [e.clientX, e.clientY];
      redraw();
    });
    canvas.addEventListener("pointerup", function () { drag = null; });
    canvas.addEventListener("pointercancel", function () { drag = null; });
    canvas.addEventListener("wheel", function (e) {
      e.preventDefault();
      view.zoom = Math.max(0.2, Math.min(20, view.zoom * Math.exp(-0.0015 * e.deltaY)));
      redraw();
    }, { passive: false });
    canvas.addEventListener("dblclick", function () { view.yaw = -0.65; view.pitch = -1.0; view.zoom = 1; redraw(); });
    Array.prototype.forEach.call(document.querySelectorAll("input[name=colourby]"), function (el) {
      el.addEventListener("change", function () { if (el.checked) setMode(el.value); });
    });
    window.addEventListener("resize", redraw);
    state.rotate = function (dyaw, dpitch) { view.yaw += dyaw; view.pitch += dpitch; draw(); };
    setMode("gauss");
  } catch (err) {
    state.error = String(err);
    throw err;
  }
})();
"""
