// planner's 3D plan viewer: plain WebGL2, no library, nothing fetched. Reads the scene from the
// <script id="planner-scene"> JSON (meshes, frame poses at sampled times, items hung on frames,
// the end-effector trace) and plays it with a time slider. URL hash: #t=SECONDS (start paused
// there). Test hook: window.plannerView {setTime, time, play, pause, show, stats}.
"use strict";
(function () {
  const scene = JSON.parse(document.getElementById("planner-scene").textContent);
  const canvas = document.getElementById("view");
  const gl = canvas.getContext("webgl2", { antialias: true, preserveDrawingBuffer: true });
  if (!gl) {
    document.getElementById("message").textContent = "This page needs WebGL2.";
    console.error("planner view: WebGL2 is not available");
    return;
  }

  function decode(text, Type) {
    const bytes = Uint8Array.from(atob(text), (c) => c.charCodeAt(0));
    return new Type(bytes.buffer);
  }

  // -- 4x4 column-major matrices ---------------------------------------------------------------
  function multiply(a, b) {
    const out = new Float32Array(16);
    for (let c = 0; c < 4; c++) {
      for (let r = 0; r < 4; r++) {
        let s = 0;
        for (let k = 0; k < 4; k++) s += a[k * 4 + r] * b[c * 4 + k];
        out[c * 4 + r] = s;
      }
    }
    return out;
  }
  function fromPose(p, o) {  // 12 numbers: a column-major 3x4 [R | t]
    return new Float32Array([p[o], p[o + 1], p[o + 2], 0, p[o + 3], p[o + 4], p[o + 5], 0,
      p[o + 6], p[o + 7], p[o + 8], 0, p[o + 9], p[o + 10], p[o + 11], 1]);
  }
  function perspective(fovy, aspect, near, far) {
    const f = 1 / Math.tan(fovy / 2), d = near - far;
    return new Float32Array([f / aspect, 0, 0, 0, 0, f, 0, 0, 0, 0, (far + near) / d, -1,
      0, 0, 2 * far * near / d, 0]);
  }
  function lookAt(eye, at, up) {
    const sub = (a, b) => [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    const cross = (a, b) => [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
      a[0] * b[1] - a[1] * b[0]];
    const unit = (a) => { const n = Math.hypot(a[0], a[1], a[2]); return a.map((x) => x / n); };
    const dot = (a, b) => a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    const z = unit(sub(eye, at)), x = unit(cross(up, z)), y = cross(z, x);
    return new Float32Array([x[0], y[0], z[0], 0, x[1], y[1], z[1], 0, x[2], y[2], z[2], 0,
      -dot(x, eye), -dot(y, eye), -dot(z, eye), 1]);
  }

  // -- shaders ----------------------------------------------------------------------------------
  function program(vertex, fragment) {
    const p = gl.createProgram();
    for (const [type, source] of [[gl.VERTEX_SHADER, vertex], [gl.FRAGMENT_SHADER, fragment]]) {
      const s = gl.createShader(type);
      gl.shaderSource(s, source);
      gl.compileShader(s);
      if (!gl.getShaderParameter(s, gl.COMPILE_STATUS)) {
        console.error("planner view: shader: " + gl.getShaderInfoLog(s));
      }
      gl.attachShader(p, s);
    }
    gl.bindAttribLocation(p, 0, "position");
    gl.linkProgram(p);
    if (!gl.getProgramParameter(p, gl.LINK_STATUS)) {
      console.error("planner view: program: " + gl.getProgramInfoLog(p));
    }
    const uniforms = {};
    for (const name of ["model", "view", "proj", "color"]) {
      uniforms[name] = gl.getUniformLocation(p, name);
    }
    return { p, uniforms };
  }
  const head = "#version 300 es\nprecision highp float;\n";
  const shaded = program(head + `
    in vec3 position; uniform mat4 model, view, proj; out vec3 eyePos;
    void main() { vec4 p = view * model * vec4(position, 1.0); eyePos = p.xyz;
                  gl_Position = proj * p; }`, head + `
    in vec3 eyePos; uniform vec4 color; out vec4 frag;
    void main() {
      vec3 n = normalize(cross(dFdx(eyePos), dFdy(eyePos)));  // flat: the face's normal
      vec3 v = normalize(-eyePos);
      if (dot(n, v) < 0.0) n = -n;
      vec3 key = normalize(vec3(0.5, 0.8, 0.6));
      float light = 0.3 + 0.5 * max(dot(n, key), 0.0) + 0.25 * max(dot(n, v), 0.0);
      frag = vec4(min(color.rgb * light, 1.0), color.a); }`);
  const flat = program(head + `
    in vec3 position; uniform mat4 model, view, proj;
    void main() { gl_Position = proj * view * model * vec4(position, 1.0); }`, head + `
    uniform vec4 color; out vec4 frag; void main() { frag = color; }`);

  function buffers(vertices, indices) {
    const vao = gl.createVertexArray();
    gl.bindVertexArray(vao);
    const vbo = gl.createBuffer();
    gl.bindBuffer(gl.ARRAY_BUFFER, vbo);
    gl.bufferData(gl.ARRAY_BUFFER, vertices, gl.STATIC_DRAW);
    gl.enableVertexAttribArray(0);
    gl.vertexAttribPointer(0, 3, gl.FLOAT, false, 0, 0);
    if (indices) {
      const ibo = gl.createBuffer();
      gl.bindBuffer(gl.ELEMENT_ARRAY_BUFFER, ibo);
      gl.bufferData(gl.ELEMENT_ARRAY_BUFFER, indices, gl.STATIC_DRAW);
    }
    gl.bindVertexArray(null);
    return vao;
  }

  // -- the scene's data ---------------------------------------------------------------------------
  const meshes = scene.meshes.map((m) => ({
    vao: buffers(decode(m.vertices, Float32Array), decode(m.triangles, Uint32Array)),
    count: 3 * m.count,
  }));
  const times = scene.times, K = times.length, F = scene.frames.length;
  const duration = scene.duration;
  const poses = decode(scene.poses, Float32Array);  // K x F x 12
  const trace = decode(scene.trace, Float32Array);  // K x 3
  const traceVao = buffers(trace, null);
  const items = scene.items.map((it) => Object.assign({}, it, { localM: fromPose(it.local, 0) }));
  const center = scene.center, radius = scene.radius;
  const grid = (function () {  // a square grid under the motion
    const step = Math.pow(10, Math.floor(Math.log10(radius)));
    const n = Math.ceil(1.5 * radius / step), z = center[2] - radius, lines = [];
    const cx = Math.round(center[0] / step) * step, cy = Math.round(center[1] / step) * step;
    for (let i = -n; i <= n; i++) {
      lines.push(cx + i * step, cy - n * step, z, cx + i * step, cy + n * step, z);
      lines.push(cx - n * step, cy + i * step, z, cx + n * step, cy + i * step, z);
    }
    return { vao: buffers(new Float32Array(lines), null), count: lines.length / 3 };
  })();

  // -- state, camera ----------------------------------------------------------------------------
  const camera = { azimuth: scene.planar ? -Math.PI / 2 : 0.6,
    elevation: scene.planar ? 1.1 : 0.35, distance: 2.6 * radius, target: center.slice() };
  const state = { t: 0, playing: true, last: null, visible: { trace: true, grid: true } };
  const lastDraw = { items: 0, visuals: 0, missing: 0, triangles: 0 };

  function sampleAt(t) {  // index k and fraction s with times[k] <= t < times[k + 1]
    if (t <= times[0]) return [0, 0];
    if (t >= times[K - 1]) return [K - 1, 0];
    let lo = 0, hi = K - 1;
    while (hi - lo > 1) { const mid = (lo + hi) >> 1; if (times[mid] <= t) lo = mid; else hi = mid; }
    return [lo, (t - times[lo]) / (times[lo + 1] - times[lo])];
  }
  function framePose(f, k, s) {
    const o = (k * F + f) * 12, p = new Float32Array(12);
    for (let i = 0; i < 12; i++) {
      p[i] = s > 0 ? (1 - s) * poses[o + i] + s * poses[o + F * 12 + i] : poses[o + i];
    }
    return fromPose(p, 0);
  }

  function draw() {
    const width = canvas.clientWidth, height = canvas.clientHeight;
    if (canvas.width !== width || canvas.height !== height) {
      canvas.width = width; canvas.height = height;
    }
    gl.viewport(0, 0, canvas.width, canvas.height);
    gl.clearColor(1, 1, 1, 1);
    gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
    gl.enable(gl.DEPTH_TEST);
    const c = camera, ce = Math.cos(c.elevation);
    const eye = [c.target[0] + c.distance * ce * Math.cos(c.azimuth),
      c.target[1] + c.distance * ce * Math.sin(c.azimuth),
      c.target[2] + c.distance * Math.sin(c.elevation)];
    const view = lookAt(eye, c.target, [0, 0, 1]);
    const proj = perspective(0.7, canvas.width / Math.max(canvas.height, 1),
      0.01 * radius, 20 * radius + c.distance);
    const [k, s] = sampleAt(state.t);
    const frames = [];
    for (let f = 0; f < F; f++) frames.push(framePose(f, k, s));
    const counts = { items: 0, visuals: 0, missing: 0, triangles: 0 };
    gl.useProgram(shaded.p);
    gl.uniformMatrix4fv(shaded.uniforms.view, false, view);
    gl.uniformMatrix4fv(shaded.uniforms.proj, false, proj);
    for (const it of items) {
      const mesh = meshes[it.mesh];
      gl.uniformMatrix4fv(shaded.uniforms.model, false, multiply(frames[it.frame], it.localM));
      gl.uniform4fv(shaded.uniforms.color, it.color);
      gl.bindVertexArray(mesh.vao);
      gl.drawElements(gl.TRIANGLES, mesh.count, gl.UNSIGNED_INT, 0);
      counts.items += 1; counts.triangles += mesh.count / 3;
      if (it.kind === "visual") counts.visuals += 1;
      if (it.kind === "missing") counts.missing += 1;
    }
    gl.useProgram(flat.p);
    gl.uniformMatrix4fv(flat.uniforms.view, false, view);
    gl.uniformMatrix4fv(flat.uniforms.proj, false, proj);
    gl.uniformMatrix4fv(flat.uniforms.model, false, fromPose([1, 0, 0, 0, 1, 0, 0, 0, 1, 0, 0, 0], 0));
    if (state.visible.grid) {
      gl.uniform4fv(flat.uniforms.color, [0.85, 0.85, 0.85, 1]);
      gl.bindVertexArray(grid.vao);
      gl.drawArrays(gl.LINES, 0, grid.count);
    }
    if (state.visible.trace) {
      gl.bindVertexArray(traceVao);  // travelled so far: dark; still to come: light
      gl.uniform4fv(flat.uniforms.color, [0.9, 0.4, 0.0, 1]);
      gl.drawArrays(gl.LINE_STRIP, 0, k + 1);
      gl.uniform4fv(flat.uniforms.color, [0.95, 0.75, 0.55, 1]);
      gl.drawArrays(gl.LINE_STRIP, k, K - k);
    }
    gl.bindVertexArray(null);
    Object.assign(lastDraw, counts);
    slider.value = String(state.t);
    clock.textContent = `t = ${state.t.toFixed(2)} s / ${duration.toFixed(2)} s`;
  }

  // -- controls ---------------------------------------------------------------------------------
  const slider = document.getElementById("time"), clock = document.getElementById("clock");
  const button = document.getElementById("play");
  document.getElementById("title").textContent = scene.title;
  slider.max = String(duration);
  slider.step = String(duration / 1000);
  function setPlaying(on) {
    state.playing = on; state.last = null;
    button.textContent = on ? "pause" : "play";
    if (on) requestAnimationFrame(tick);
  }
  function tick(now) {
    if (!state.playing) return;
    if (state.last !== null) state.t = Math.min(duration, state.t + (now - state.last) / 1000);
    state.last = now;
    draw();
    if (state.t >= duration) setPlaying(false); else requestAnimationFrame(tick);
  }
  button.addEventListener("click", () => {
    if (!state.playing && state.t >= duration) state.t = 0;
    setPlaying(!state.playing);
  });
  slider.addEventListener("input", () => { state.t = Number(slider.value); draw(); });
  let drag = null;
  canvas.addEventListener("pointerdown", (e) => { drag = [e.clientX, e.clientY]; });
  window.addEventListener("pointerup", () => { drag = null; });
  window.addEventListener("pointermove", (e) => {
    if (!drag) return;
    camera.azimuth -= 0.01 * (e.clientX - drag[0]);
    camera.elevation = Math.max(-1.5, Math.min(1.5, camera.elevation + 0.01 * (e.clientY - drag[1])));
    drag = [e.clientX, e.clientY];
    draw();
  });
  canvas.addEventListener("wheel", (e) => {
    e.preventDefault();
    camera.distance *= Math.exp(0.001 * e.deltaY);
    draw();
  }, { passive: false });
  window.addEventListener("resize", draw);
  window.addEventListener("keydown", (e) => { if (e.key === " ") button.click(); });

  window.plannerView = {
    setTime(t) { setPlaying(false); state.t = Math.max(0, Math.min(duration, t)); draw(); },
    time() { return state.t; },
    play() { setPlaying(true); },
    pause() { setPlaying(false); },
    show(what, on) { state.visible[what] = on; draw(); },
    stats() {
      return Object.assign({ webgl: gl.getParameter(gl.VERSION), error: gl.getError(),
        duration, samples: K }, lastDraw);
    },
  };
  const start = /(?:^#|&)t=([0-9.eE+-]+)/.exec(window.location.hash);
  if (start) window.plannerView.setTime(Number(start[1])); else { draw(); setPlaying(true); }
})();
