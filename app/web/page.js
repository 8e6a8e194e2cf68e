// The page's script (app/web/page.py embeds it with the scene's data): draws the scene with WebGL2 the
// way app/gl/renderer.py draws it, and takes the lab's keys and mouse.
//
// Nothing about the lighting is decided here. The programs are the renderer's variants for every state
// the keys reach, looked up in a table made in Python (app/web/page.py: _programs); the Draw and Lights
// block bytes are the renderer's (draw_block under each draw's own state, Scene.state_at; lights_block),
// copied as they are while the camera stays where the scene put it; the meshes of every grid size and
// terrain are the lab's. The script sets the Draw block's state words the keys change (as draw_block
// writes them for those states), puts each draw's enabled lights' records in slot order (the frame's
// lights, or the draw's own: keys 1-8 turn a slot over in every set that has it, as LabState does),
// and, after a camera move, recomputes in float64 the view-dependent words of every draw that has no
// View of its own (the lab's camera moves the frame's View only): World·View (transposed), the normal
// matrix (inverse-transpose of the 4x4, d3d.normal_matrix) and its lights' view-space position and
// direction (d3d.to_view).
"use strict";
(function () {
  const DATA = JSON.parse(document.getElementById("scene-data").textContent);
  const W = DATA.width, H = DATA.height, L = DATA.layout, DF = L.draw_field, LF = L.light_field;
  const params = new URLSearchParams(location.search);
  if (params.has("bare")) document.body.classList.add("bare");
  const canvas = document.getElementById("frame");
  canvas.width = W; canvas.height = H;
  canvas.style.width = W + "px"; canvas.style.height = H + "px";   // 1:1, whatever the zoom of the page

  function fail(line) {
    const e = document.createElement("div");
    e.id = "error"; e.textContent = line;
    document.body.replaceChildren(e);
    window.d3d9gl = { error: line };
  }

  const gl = canvas.getContext("webgl2", { antialias: false, alpha: false, depth: false, stencil: false,
                                            preserveDrawingBuffer: true, powerPreference: "high-performance" });
  if (!gl) {
    fail("This page needs WebGL2, which this browser does not offer (or has turned off).");
    return;
  }
  // Flat shading takes D3D9's first vertex: the extension where there is one, else each flat draw is
  // drawn from a triangle list whose vertices are rotated so the first one comes last (same winding).
  const provoking = gl.getExtension("WEBGL_provoking_vertex");

  function bytes(b64) {
    const s = atob(b64), a = new Uint8Array(s.length);
    for (let i = 0; i < s.length; i++) a[i] = s.charCodeAt(i);
    return a;
  }
  function base64(u8) {
    let s = "";
    for (let i = 0; i < u8.length; i += 0x8000) s += String.fromCharCode.apply(null, u8.subarray(i, i + 0x8000));
    return btoa(s);
  }

  // --- programs ------------------------------------------------------------------------------------
  const programs = {};
  function shader(type, source, label) {
    const s = gl.createShader(type);
    gl.shaderSource(s, source);
    gl.compileShader(s);
    if (!gl.getShaderParameter(s, gl.COMPILE_STATUS)) throw new Error(label + ": " + gl.getShaderInfoLog(s));
    return s;
  }
  const P = DATA.programs, head = (i) => P.heads[i].map((k) => P.lines[k]).join("\n");
  function program(vid) {
    let p = programs[vid];
    if (p) return p;
    const [vh, fh] = P.variants[vid], vs = head(vh) + P.tails.vert, fs = head(fh) + P.tails.frag;
    const label = vs.split("\n").find((l) => l.startsWith("// variant: "));
    p = gl.createProgram();
    gl.attachShader(p, shader(gl.VERTEX_SHADER, vs, label));
    gl.attachShader(p, shader(gl.FRAGMENT_SHADER, fs, label));
    gl.linkProgram(p);
    if (!gl.getProgramParameter(p, gl.LINK_STATUS)) throw new Error(label + ": " + gl.getProgramInfoLog(p));
    [["Lights", 0], ["Draw", 1]].forEach(([name, binding]) => {
      const index = gl.getUniformBlockIndex(p, name);
      if (index !== gl.INVALID_INDEX) gl.uniformBlockBinding(p, index, binding);
    });
    p.id = vid;
    return (programs[vid] = p);
  }
  // The variant of mesh i under render state st with these lights on: "class|shademode|LCVN|counts".
  function variantOf(i, st, counts) {
    const bit = (v) => (v ? "1" : "0");
    return P.table[P.classes[i] + "|" + st.shademode + "|" + bit(st.lighting) + bit(st.specularenable) +
                   bit(st.localviewer) + bit(st.normalizenormals) + "|" + counts];
  }

  // --- meshes: FVF bytes and 16-bit indices as the scene holds them, one Draw block each -----------
  const meshes = DATA.meshes.map((m) => {
    const block = bytes(m.draw);
    return Object.assign({}, m, {
      base: new Uint8Array(block), block: block, floats: new Float32Array(block.buffer),
      ints: new Int32Array(block.buffer), vbo: null, ibo: null, listIbo: null, listCount: 0, vaos: {},
      ubo: gl.createBuffer(), blockKey: null });
  });
  function buffers(m) {
    if (m.vbo) return;
    m.vbo = gl.createBuffer();
    gl.bindBuffer(gl.ARRAY_BUFFER, m.vbo);
    gl.bufferData(gl.ARRAY_BUFFER, bytes(m.vertices), gl.STATIC_DRAW);
    if (m.indices) {
      m.ibo = gl.createBuffer();
      gl.bindBuffer(gl.ELEMENT_ARRAY_BUFFER, m.ibo);
      gl.bufferData(gl.ELEMENT_ARRAY_BUFFER, bytes(m.indices), gl.STATIC_DRAW);
    }
  }
  // The draw as a triangle list, each triangle rotated so that D3D9's (GL's first-vertex) provoking
  // vertex is last, for WebGL's default last-vertex convention (Draw.triangles in app/scene/model.py).
  function lastVertexList(m) {
    if (m.listIbo) return;
    const idx = m.indices ? new Uint16Array(bytes(m.indices).buffer) : null;
    const at = (i) => (idx ? idx[i] : i), n = m.count;
    const t = m.primitive === "trianglelist" ? Math.floor(n / 3) : Math.max(n - 2, 0);
    const out = new Uint32Array(3 * t);
    for (let i = 0; i < t; i++) {
      let a, b, c;                       // provoking vertex first, GL's winding
      if (m.primitive === "trianglelist") { a = at(3 * i); b = at(3 * i + 1); c = at(3 * i + 2); }
      else if (m.primitive === "trianglestrip") {
        a = at(i); b = at(i % 2 ? i + 2 : i + 1); c = at(i % 2 ? i + 1 : i + 2);
      } else { a = at(i + 1); b = at(i + 2); c = at(0); }
      out[3 * i] = b; out[3 * i + 1] = c; out[3 * i + 2] = a;
    }
    m.listIbo = gl.createBuffer();
    gl.bindBuffer(gl.ELEMENT_ARRAY_BUFFER, m.listIbo);
    gl.bufferData(gl.ELEMENT_ARRAY_BUFFER, out, gl.STATIC_DRAW);
    m.listCount = out.length;
  }
  function vertexArray(p, m, list) {
    const key = p.id + (list ? "/list" : "");
    if (m.vaos[key]) return m.vaos[key];
    gl.bindVertexArray(null);            // an index buffer bound below must not land in another's VAO
    buffers(m);
    if (list) lastVertexList(m);
    const vao = gl.createVertexArray();
    gl.bindVertexArray(vao);
    gl.bindBuffer(gl.ARRAY_BUFFER, m.vbo);
    for (const [name, size, type, normalized, offset] of m.attributes) {
      const loc = gl.getAttribLocation(p, name);
      if (loc < 0) continue;             // not read by this variant: padding
      gl.enableVertexAttribArray(loc);
      gl.vertexAttribPointer(loc, size, gl[type.slice(3)], normalized, m.stride, offset);
    }
    const ibo = list ? m.listIbo : m.ibo;
    if (ibo) gl.bindBuffer(gl.ELEMENT_ARRAY_BUFFER, ibo);
    gl.bindVertexArray(null);
    return (m.vaos[key] = vao);
  }

  // --- the render target: RGBA8 and a 24-bit depth buffer, as offscreen_framebuffer ----------------
  const fbo = gl.createFramebuffer();
  gl.bindFramebuffer(gl.FRAMEBUFFER, fbo);
  [[gl.RGBA8, gl.COLOR_ATTACHMENT0], [gl.DEPTH_COMPONENT24, gl.DEPTH_ATTACHMENT]].forEach(([format, at]) => {
    const rb = gl.createRenderbuffer();
    gl.bindRenderbuffer(gl.RENDERBUFFER, rb);
    gl.renderbufferStorage(gl.RENDERBUFFER, format, W, H);
    gl.framebufferRenderbuffer(gl.FRAMEBUFFER, at, gl.RENDERBUFFER, rb);
  });
  if (gl.checkFramebufferStatus(gl.FRAMEBUFFER) !== gl.FRAMEBUFFER_COMPLETE) {
    fail("This browser's WebGL2 cannot make an RGBA8 target with a 24-bit depth buffer.");
    return;
  }

  // --- the lab's state: key overrides on every draw's render state, lights, grid/terrain, camera ----
  // Sets of light slots (page.py: _LightSets): the frame's, and the draws' own; a slot is on where its
  // scene state says so, turned over where keys 1-8 flipped its index (in every set that has it).
  const lightSets = DATA.lights.sets.map((set) => Object.assign({}, set, {
    slots: set.slots.map((s) => Object.assign({}, s, { rec: new Float32Array(bytes(s.record).buffer), view: null })),
    ubo: gl.createBuffer() }));
  const frameLights = lightSets[DATA.lights.frame];
  const flipped = new Set();
  const isOn = (set, s) => s.enabled !== flipped.has(s.index);
  const enabled = (set) => set.slots.filter((s) => isOn(set, s));
  const countsOf = (set) => DATA.light_types.map((t) => enabled(set).filter((s) => s.type === t).length).join("");
  const start = { config: DATA.config };
  let overrides = {}, config = DATA.config, log = "";
  const rig = {};
  function resetCamera() {
    Object.assign(rig, { eye: DATA.camera.eye.slice(), at: DATA.camera.at.slice(), up: DATA.camera.up.slice(),
                         moved: false });
    rig.start = Math.max(norm(sub(rig.at, rig.eye)), 1e-6);
    return "camera reset";
  }
  const onoff = (v) => (typeof v === "boolean" ? (v ? "on" : "off") : String(v));
  const sceneState = () => Object.assign({}, DATA.state, overrides);
  const drawState = (m) => Object.assign({}, m.state, overrides);

  function setState(changes) {
    Object.assign(overrides, changes);
    return Object.entries(changes).map(([k, v]) => k + " = " + onoff(v)).join(", ");
  }
  const toggle = (name) => () => setState({ [name]: !sceneState()[name] });
  function cycleShade(step) {
    let cur = sceneState().shademode;
    if (cur === "phong") cur = "gouraud";
    const c = DATA.shade_cycle, i = c.indexOf(cur);
    return setState({ shademode: c[(i + step + c.length) % c.length] });
  }
  function toggleLight(index) {              // LabState.toggle_light
    const s = frameLights.slots.find((x) => x.index === index), max = DATA.max_active_lights;
    if (!isOn(frameLights, s) && enabled(frameLights).length >= max)
      return "light " + index + " stays off: D3D9 hardware enables at most " + max + " lights";
    for (const [where, id] of DATA.lights.checks) {     // a draw with its own lights: the slot turns there too
      const set = lightSets[id], mine = set.slots.find((x) => x.index === index);
      if (mine && !isOn(set, mine) && enabled(set).length >= max)
        return "light " + index + " stays off: " + where + " would have more than " + max + " lights on";
    }
    if (flipped.has(index)) flipped.delete(index); else flipped.add(index);
    return "light " + index + " (" + s.type + ") " + onoff(isOn(frameLights, s));
  }
  function move(key) {
    const next = DATA.configs[config].next[key];
    if (!next) return null;
    if (next[0] !== null) config = next[0];
    return next[1];
  }
  function reset() {
    overrides = {};
    flipped.clear();
    config = start.config;
    resetCamera();
    return "everything reset to the scene file";
  }
  const ACTIONS = {
    M: () => cycleShade(1), "shift+M": () => cycleShade(-1), L: toggle("lighting"), C: toggle("specularenable"),
    V: toggle("localviewer"), N: toggle("normalizenormals"), G: () => move("G"), "shift+G": () => move("shift+G"),
    B: () => move("B"), "shift+B": () => move("shift+B"), backspace: () => move("shift+B"),
    R: resetCamera, "shift+R": reset,
  };
  for (let i = 1; i <= 8; i++) ACTIONS[String(i)] = ACTIONS["kp_" + i] = () => toggleLight(i - 1);

  // The lab's key names (app/lab/keys.py): "M", "shift+M", "1", "kp_1", "backspace".
  function keyName(e) {
    let n = null;
    if (/^Key[A-Z]$/.test(e.code)) n = e.code.slice(3);
    else if (/^Digit[0-9]$/.test(e.code)) n = e.code.slice(5);
    else if (/^Numpad[0-9]$/.test(e.code)) n = "kp_" + e.code.slice(6);
    else if (e.code === "Backspace") n = "backspace";
    return n === null ? null : (e.shiftKey ? "shift+" + n : n);
  }
  function onKey(name) {
    const act = ACTIONS[name] || ACTIONS[name.split("+").pop()];
    if (!act) return null;
    const line = act();
    if (line) log = line;
    dirty = true;
    showPanel();
    return line;
  }

  // --- the camera (app/lab/camera.py's CameraRig moves; the view as D3DXMatrixLookAtLH) ---------------
  function sub(a, b) { return [a[0] - b[0], a[1] - b[1], a[2] - b[2]]; }
  function add(a, b) { return [a[0] + b[0], a[1] + b[1], a[2] + b[2]]; }
  function scale(a, s) { return [a[0] * s, a[1] * s, a[2] * s]; }
  function dot(a, b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
  function cross(a, b) { return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]; }
  function norm(a) { return Math.sqrt(dot(a, a)); }
  function normalize(a) { const n = norm(a); return n > 0 ? scale(a, 1 / n) : [0, 0, 0]; }
  function orbited(yaw, pitch) {
    const axis = normalize(rig.up), offset = sub(rig.eye, rig.at), r = norm(offset);
    if (!(r > 0)) return null;
    const vertical = dot(offset, axis);
    let horizontal = sub(offset, scale(axis, vertical));
    const h = norm(horizontal);
    if (h > 1e-12 * r) horizontal = scale(horizontal, 1 / h);
    else horizontal = normalize(cross(axis, Math.abs(axis[0]) < 0.9 ? [1, 0, 0] : [0, 0, 1]));
    const theta = Math.min(Math.max(Math.atan2(h, vertical) - pitch, 0.02), Math.PI - 0.02);
    horizontal = add(scale(horizontal, Math.cos(yaw)), scale(cross(axis, horizontal), Math.sin(yaw)));
    return add(rig.at, scale(add(scale(axis, Math.cos(theta)), scale(horizontal, Math.sin(theta))), r));
  }
  // How far an eye is above the terrain plus the margin, in the first block's own space: lab/camera.py's
  // ground_clearance, the height field evaluated in float64 as HeightField.height does.
  const ground = DATA.camera.ground;
  const groundSamples = ground && ground.kind === "heightmap" ? new Float64Array(bytes(ground.samples).buffer) : null;
  function fieldHeight(x, z) {
    const g = ground;
    if (g.kind === "waves") {
      const kx = 2 * Math.PI / g.wavelength[0], kz = 2 * Math.PI / g.wavelength[1];
      return g.height + g.amplitude * Math.sin(kx * x + g.phase[0]) * Math.cos(kz * z + g.phase[1]);
    }
    if (g.kind !== "heightmap") return g.height;
    const clip = (v, hi) => Math.min(Math.max(v, 0), hi);
    const u = clip((x - g.origin[0]) / g.spacing, g.cols - 1), v = clip((z - g.origin[1]) / g.spacing, g.rows - 1);
    const u0 = Math.min(Math.floor(u), Math.max(g.cols - 2, 0)), v0 = Math.min(Math.floor(v), Math.max(g.rows - 2, 0));
    const u1 = Math.min(u0 + 1, g.cols - 1), v1 = Math.min(v0 + 1, g.rows - 1), fu = u - u0, fv = v - v0;
    const at = (r, c) => groundSamples[r * g.cols + c];
    const top = at(v0, u0) * (1 - fu) + at(v0, u1) * fu, bot = at(v1, u0) * (1 - fu) + at(v1, u1) * fu;
    return g.height + (top * (1 - fv) + bot * fv);
  }
  function clearance(eye) {
    const m = ground.to_block, p = [eye[0], eye[1], eye[2], 1], q = [0, 0, 0, 0];
    for (let j = 0; j < 4; j++) for (let i = 0; i < 4; i++) q[j] += p[i] * m[4 * i + j];
    const [x, y, z] = q[3] ? [q[0] / q[3], q[1] / q[3], q[2] / q[3]] : q;
    return y - (ground.base + fieldHeight(x, z)) - ground.margin;
  }
  // CameraRig.orbit: a pitch that would take the eye below the ground stops at it, a turn that would
  // even without pitch is not made, an eye already below may always move up.
  function orbit(dx, dy) {
    const k = DATA.camera.orbit_per_pixel, yaw = dx * k, pitch = dy * k, eye = orbited(yaw, pitch);
    if (!eye) return;
    rig.moved = true;
    if (!ground || clearance(eye) >= Math.min(0, clearance(rig.eye))) { rig.eye = eye; return; }
    if (clearance(orbited(yaw, 0)) < 0) return;
    let lo = 0, hi = 1;                 // the largest share of the pitch that keeps the eye clear
    for (let i = 0; i < 40; i++) {
      const mid = (lo + hi) / 2;
      if (clearance(orbited(yaw, mid * pitch)) >= 0) lo = mid; else hi = mid;
    }
    rig.eye = orbited(yaw, lo * pitch);
  }
  function pan(dx, dy) {
    const f = normalize(sub(rig.at, rig.eye)), r = normalize(cross(rig.up, f)), u = cross(f, r);
    const s = norm(sub(rig.at, rig.eye)) * DATA.camera.pan_per_pixel;
    const delta = scale(add(scale(r, -dx), scale(u, dy)), s);
    rig.eye = add(rig.eye, delta); rig.at = add(rig.at, delta); rig.moved = true;
  }
  function zoom(steps) {
    const offset = sub(rig.eye, rig.at), r = norm(offset), c = DATA.camera;
    if (!(r > 0)) return;
    let limit = Infinity;
    if (c.far !== null && c.corners) {
      const f = normalize(sub(rig.at, rig.eye));
      limit = c.far * (1 - c.far_margin) - Math.max(...c.corners.map((p) => dot(sub(p, rig.at), f)));
    }
    let nr = Math.min(Math.max(r * Math.pow(c.zoom_per_step, steps), 1e-3 * rig.start), 1e3 * rig.start);
    if (nr > r) nr = Math.min(nr, Math.max(limit, r));
    rig.eye = add(rig.at, scale(offset, nr / r)); rig.moved = true;
  }
  function lookAtLH(eye, at, up) {
    const z = normalize(sub(at, eye)), x = normalize(cross(up, z)), y = cross(z, x);
    return [x[0], y[0], z[0], 0, x[1], y[1], z[1], 0, x[2], y[2], z[2], 0,
            -dot(x, eye), -dot(y, eye), -dot(z, eye), 1];
  }
  function mul(a, b) {                  // row-major 4x4, row vectors: (a·b)
    const o = new Array(16);
    for (let i = 0; i < 4; i++) for (let j = 0; j < 4; j++) {
      let s = 0;
      for (let k = 0; k < 4; k++) s += a[4 * i + k] * b[4 * k + j];
      o[4 * i + j] = s;
    }
    return o;
  }
  function inverse(m) {                 // [inverse, determinant], Gauss-Jordan with partial pivoting
    const a = m.slice(), inv = [1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1];
    let det = 1;
    for (let c = 0; c < 4; c++) {
      let p = c;
      for (let r = c + 1; r < 4; r++) if (Math.abs(a[4 * r + c]) > Math.abs(a[4 * p + c])) p = r;
      if (a[4 * p + c] === 0) return [null, 0];
      if (p !== c) {
        for (let k = 0; k < 4; k++) {
          [a[4 * c + k], a[4 * p + k]] = [a[4 * p + k], a[4 * c + k]];
          [inv[4 * c + k], inv[4 * p + k]] = [inv[4 * p + k], inv[4 * c + k]];
        }
        det = -det;
      }
      const d = a[4 * c + c];
      det *= d;
      for (let k = 0; k < 4; k++) { a[4 * c + k] /= d; inv[4 * c + k] /= d; }
      for (let r = 0; r < 4; r++) {
        if (r === c) continue;
        const f = a[4 * r + c];
        for (let k = 0; k < 4; k++) { a[4 * r + k] -= f * a[4 * c + k]; inv[4 * r + k] -= f * inv[4 * c + k]; }
      }
    }
    return [inv, det];
  }
  // d3d.normal_matrix: the upper-left 3x3 of the 4x4's inverse-transpose; World·View's own 3x3 where
  // the 4x4 is singular at float32 precision (|det| against the product of its row lengths).
  function normalMatrix(m) {
    let bound = 1;
    for (let i = 0; i < 4; i++) bound *= Math.hypot(m[4 * i], m[4 * i + 1], m[4 * i + 2], m[4 * i + 3]);
    const [inv, det] = inverse(m);
    const out = [];
    for (let r = 0; r < 3; r++) for (let c = 0; c < 3; c++)
      out.push(inv && Math.abs(det) > DATA.camera.flt_epsilon * bound ? inv[4 * c + r] : m[4 * r + c]);
    return out;                          // row-major 3x3: out[3 r + c]
  }

  // --- blocks --------------------------------------------------------------------------------------
  let cameraKey = null, view = DATA.camera.view;
  function updateCamera() {
    const key = rig.moved ? JSON.stringify([rig.eye, rig.at, rig.up]) : "scene";
    if (key === cameraKey) return;
    cameraKey = key;
    view = rig.moved ? lookAtLH(rig.eye, rig.at, rig.up) : DATA.camera.view;
    if (rig.moved && DATA.camera.float32_view) view = view.map(Math.fround);   // Camera.view: f32(LookAtLH)
    for (const s of [].concat(...lightSets.filter((set) => set.follows_camera).map((set) => set.slots))) {
      if (!rig.moved) { s.view = null; continue; }   // d3d.to_view: position with w = 1, direction with w = 0
      const p = s.position, d = s.direction, pos = [], dir = [];
      for (let j = 0; j < 3; j++) {
        pos.push(p[0] * view[j] + p[1] * view[4 + j] + p[2] * view[8 + j] + view[12 + j]);
        dir.push(d[0] * view[j] + d[1] * view[4 + j] + d[2] * view[8 + j]);
      }
      s.view = [pos, normalize(dir)];
    }
    for (const m of meshes) m.blockKey = null;
  }
  function lightsBlock(set) {
    const buf = new ArrayBuffer(4 * L.lights_words), f = new Float32Array(buf), ints = new Int32Array(buf);
    const on = enabled(set).map((s) => [DATA.light_types.indexOf(s.type), s]);
    on.sort((a, b) => a[0] - b[0] || a[1].index - b[1].index);      // slot order: by type, then index
    on.forEach(([type, s], k) => {
      const b = k * L.light_words;
      f.set(s.rec, b);
      if (s.view) {
        if (s.type !== "directional") f.set(s.view[0], b + LF.position);   // as lights_block: unused there
        f.set(s.view[1], b + LF.direction);
      }
      ints[L.lights_types + k] = type;
    });
    ints[L.lights_count] = on.length;
    return new Uint8Array(buf);
  }
  function drawBlock(m, st) {
    const key = [st.lighting, st.specularenable, st.localviewer, st.normalizenormals].join();
    if (key === m.blockKey) return;
    m.block.set(m.base);
    if (rig.moved && !m.own_view) {     // a draw's own View stays where the scene put it
      const wv = mul(m.world, view), nm = normalMatrix(wv), f = m.floats;
      for (let k = 0; k < 16; k++) f[DF.world_view + k] = wv[4 * (k % 4) + (k >> 2)];   // transposed
      for (let c = 0; c < 3; c++) for (let r = 0; r < 3; r++) f[DF.normal_matrix + 4 * c + r] = nm[3 * r + c];
    }
    const ints = m.ints;                 // the states draw_block writes for the uber variant
    ints[DF.lighting] = st.lighting && !m.rhw ? 1 : 0;
    ints[DF.specular] = st.specularenable ? 1 : 0;
    ints[DF.localviewer] = st.localviewer ? 1 : 0;
    ints[DF.normalizenormals] = st.normalizenormals ? 1 : 0;
    gl.bindBuffer(gl.UNIFORM_BUFFER, m.ubo);
    gl.bufferData(gl.UNIFORM_BUFFER, m.block, gl.DYNAMIC_DRAW);
    m.blockKey = key;
  }

  // --- a frame (Renderer._replay) ----------------------------------------------------------------------
  const MODES = { trianglelist: gl.TRIANGLES, trianglestrip: gl.TRIANGLE_STRIP, trianglefan: gl.TRIANGLE_FAN };
  const ZFUNCS = { never: gl.NEVER, less: gl.LESS, equal: gl.EQUAL, lessequal: gl.LEQUAL, greater: gl.GREATER,
                   notequal: gl.NOTEQUAL, greaterequal: gl.GEQUAL, always: gl.ALWAYS };
  let dirty = true;
  function draw() {
    updateCamera();
    gl.bindFramebuffer(gl.FRAMEBUFFER, fbo);
    gl.viewport(0, 0, W, H);
    gl.depthMask(true);
    gl.clearColor(DATA.clear[0], DATA.clear[1], DATA.clear[2], DATA.clear[3]);
    gl.clearDepth(DATA.clear_z);
    gl.clear(gl.COLOR_BUFFER_BIT | gl.DEPTH_BUFFER_BIT);
    const written = new Set();
    for (const id of DATA.configs[config].draws) {
      const m = meshes[id], st = drawState(m), set = lightSets[m.lights];
      if (!written.has(set)) {           // each set's Lights block once a frame
        gl.bindBuffer(gl.UNIFORM_BUFFER, set.ubo);
        gl.bufferData(gl.UNIFORM_BUFFER, lightsBlock(set), gl.DYNAMIC_DRAW);
        written.add(set);
      }
      gl.bindBufferBase(gl.UNIFORM_BUFFER, 0, set.ubo);
      if (st.cullmode === "none") gl.disable(gl.CULL_FACE);
      else {                             // D3D's counter-clockwise is GL's clockwise (y is mirrored)
        gl.enable(gl.CULL_FACE); gl.frontFace(gl.CCW); gl.cullFace(st.cullmode === "ccw" ? gl.BACK : gl.FRONT);
      }
      if (st.zenable) { gl.enable(gl.DEPTH_TEST); gl.depthFunc(ZFUNCS[st.zfunc]); }
      else gl.disable(gl.DEPTH_TEST);
      gl.depthMask(st.zwriteenable);
      const flat = st.shademode === "flat", list = flat && !provoking;
      if (provoking) provoking.provokingVertexWEBGL(flat ? provoking.FIRST_VERTEX_CONVENTION_WEBGL
                                                         : provoking.LAST_VERTEX_CONVENTION_WEBGL);
      const p = program(variantOf(id, st, countsOf(set)));
      drawBlock(m, st);
      gl.useProgram(p);
      gl.bindBufferBase(gl.UNIFORM_BUFFER, 1, m.ubo);
      gl.bindVertexArray(vertexArray(p, m, list));
      if (list) gl.drawElements(gl.TRIANGLES, m.listCount, gl.UNSIGNED_INT, 0);
      else if (m.indices) gl.drawElements(MODES[m.primitive], m.count, gl.UNSIGNED_SHORT, 0);
      else gl.drawArrays(MODES[m.primitive], 0, m.count);
    }
    gl.bindVertexArray(null);
    // Onto the canvas, mirrored: the target's row 0 is D3D's top row (the vertex stage mirrors y).
    gl.bindFramebuffer(gl.READ_FRAMEBUFFER, fbo);
    gl.bindFramebuffer(gl.DRAW_FRAMEBUFFER, null);
    gl.blitFramebuffer(0, 0, W, H, 0, H, W, 0, gl.COLOR_BUFFER_BIT, gl.NEAREST);
    gl.bindFramebuffer(gl.FRAMEBUFFER, null);
    dirty = false;
  }
  function read() {                      // (H, W, 4) RGBA bytes, top row first, as Renderer.render
    const out = new Uint8Array(4 * W * H);
    gl.bindFramebuffer(gl.FRAMEBUFFER, fbo);
    gl.readPixels(0, 0, W, H, gl.RGBA, gl.UNSIGNED_BYTE, out);
    gl.bindFramebuffer(gl.FRAMEBUFFER, null);
    return out;
  }

  // --- the panel: the lab's words (LabState.summary and title) and the fps -------------------------------
  function words() {
    const st = sceneState(), on = enabled(frameLights).map((s) => String(s.index));
    const differ = DATA.differ ? " (draws differ)" : "";    // some draw has its own lights or material
    return [st.shademode, "lighting " + onoff(st.lighting), "lights " + (on.length ? on.join(" ") : "none") + differ,
            "specular " + onoff(st.specularenable), "local viewer " + onoff(st.localviewer),
            "normalize " + onoff(st.normalizenormals), st.fillmode].concat(DATA.configs[config].words);
  }
  function title(fps) {
    const parts = words().slice(0, 3).concat(fps === null ? [] : [Math.round(fps) + " fps"]);
    return parts.join(", ") + " - " + DATA.scene;
  }
  let fps = null;
  const el = (id) => document.getElementById(id);
  function showPanel() {
    el("title").textContent = title(fps);
    el("state").textContent = words().join(", ");
    el("log").textContent = log;
  }
  el("keys").textContent = "keys:\n" + DATA.keys.map(([k, h]) => "  " + k.padEnd(20) + h).join("\n");

  // --- input and the frame loop ------------------------------------------------------------------------
  window.addEventListener("keydown", (e) => {
    if (e.ctrlKey || e.metaKey || e.altKey || e.repeat) return;     // the browser's own; once per press
    const name = keyName(e);
    if (name !== null && (ACTIONS[name] || ACTIONS[name.split("+").pop()])) { e.preventDefault(); onKey(name); }
  });
  let dragging = null, last = null;
  canvas.addEventListener("contextmenu", (e) => e.preventDefault());
  canvas.addEventListener("mousedown", (e) => {
    dragging = e.button === 0 ? "left" : e.button === 2 ? "right" : null;
    last = [e.clientX, e.clientY];
    canvas.focus();
  });
  window.addEventListener("mouseup", () => { dragging = null; });
  window.addEventListener("mousemove", (e) => {
    if (!dragging) return;
    const dx = e.clientX - last[0], dy = e.clientY - last[1];
    last = [e.clientX, e.clientY];
    if (dx || dy) { (dragging === "left" ? orbit : pan)(dx, dy); dirty = true; }
  });
  canvas.addEventListener("wheel", (e) => {
    e.preventDefault();
    const steps = -e.deltaY / 100;       // > 0: away from the user, zoom in (as glfw's wheel)
    if (steps) { zoom(steps); dirty = true; }
  }, { passive: false });

  // A frame is drawn when something changed (not on every animation frame, as the lab's window does:
  // a page left open should not keep a laptop busy); the fps shown is the rate its frames allow, each
  // timed until it is done (a 1-pixel read of the canvas waits for it).
  const px = new Uint8Array(4);
  function timedDraw() {
    const t0 = performance.now();
    draw();
    gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, px);
    const ms = Math.max(performance.now() - t0, 0.01);
    fps = fps === null ? 1000 / ms : 0.7 * fps + 300 / ms;
  }
  function tick() {
    if (dirty) timedDraw();
    showPanel();
    requestAnimationFrame(tick);
  }
  resetCamera();
  try {
    timedDraw();
  } catch (e) {                          // a variant this browser's WebGL2 refuses: say so, in one line
    fail("This page could not draw the scene with this browser's WebGL2: " + String(e.message).split("\n")[0]);
    return;
  }
  showPanel();
  requestAnimationFrame(tick);

  // For tests and measurements (tests/web/): the same actions as the keys and the mouse, the frame.
  window.d3d9gl = {
    provoking: provoking ? "WEBGL_provoking_vertex" : "reordered indices",
    key: (name) => onKey(name),
    drag: (button, dx, dy) => { (button === "left" ? orbit : pan)(dx, dy); dirty = true; },
    clearance: (points) => points.map((p) => (ground ? clearance(p) : null)),
    wheel: (steps) => { zoom(steps); dirty = true; },
    frame: () => { draw(); return base64(read()); },
    words: () => words(),
    sources: (i) => {                    // the vertex and fragment source mesh i of the frame is drawn with
      const id = DATA.configs[config].draws[i], st = drawState(meshes[id]);
      const [vh, fh] = P.variants[variantOf(id, st, countsOf(lightSets[meshes[id].lights]))];
      return [head(vh) + P.tails.vert, head(fh) + P.tails.frag];
    },
    title: () => title(null),
    panel: () => [el("title").textContent, el("state").textContent, el("log").textContent],
    camera: () => ({ eye: rig.eye, at: rig.at, up: rig.up, moved: rig.moved }),
    lightsBlock: (i) => { updateCamera(); return base64(lightsBlock(lightSets[meshes[DATA.configs[config].draws[i]].lights])); },
    drawBlock: (i) => { draw(); return base64(meshes[DATA.configs[config].draws[i]].block); },
    bench: (n) => {                      // frames per second drawing n frames, each waited for
      const t0 = performance.now();
      for (let i = 0; i < n; i++) {
        cameraKey = null;                // a moving camera's cost: every block rewritten
        draw();
        gl.readPixels(0, 0, 1, 1, gl.RGBA, gl.UNSIGNED_BYTE, px);
      }
      return (1000 * n) / (performance.now() - t0);
    },
  };
})();
