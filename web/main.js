// The page of `safeteleop serve` (docs/serve.md): a 3-D view of the live flight, a HUD, a strip chart,
// keyboard and gamepad input sent to the server, controls. World frame W, z up, SI units.
// window.safeteleop exposes the page state (tests/e2e/fly.mjs reads it).
import * as THREE from 'three';
import { OrbitControls } from 'three/addons/controls/OrbitControls.js';
import { ConvexGeometry } from 'three/addons/geometries/ConvexGeometry.js';

const S = (window.safeteleop = {
  connected: false, client: null, hello: null, frame: null, frames: 0, statusCounts: {},
  startP: null, maxTravel: 0, maxCorrective: 0, minClearance: Infinity, latencies: [], latencyParts: [], errors: [], saved: null,
  webgl: false, renderMs: 0, loopLagMs: 0, noRender: false, input: { h: [0, 0, 0], seq: 0, source: 'keyboard' }, rumble: { count: 0, last: 0 },
  gamepad: null, closeReason: '', lost: false, warnings: [], assistOff: false,
});

// ---------------------------------------------------------------- WebSocket
let ws = null;
function connect() {
  ws = new WebSocket((location.protocol === 'https:' ? 'wss://' : 'ws://') + location.host + '/ws');
  ws.onopen = () => { S.connected = true; lastFrameAt = performance.now(); setText('hud-link', 'connected'); };
  ws.onclose = (ev) => {
    S.connected = false;
    S.closeReason = ev.reason || (ev.code === 1006 ? 'the server is not reachable' : `closed (${ev.code})`);
    setLost(true, S.closeReason);
    setTimeout(connect, 1000);
  };
  ws.onmessage = (ev) => {
    let m;
    try { m = JSON.parse(ev.data); } catch { return; }
    if (m.type === 'state') onState(m);
    else if (m.type === 'hello') onHello(m);
    else if (m.type === 'welcome') S.client = m.client;
    else if (m.type === 'error') { S.errors.push(m.reason); setText('message', 'server: ' + m.reason); }
    else if (m.type === 'saved') { S.saved = m; setText('message', 'saved to ' + m.dir); }
  };
}
function send(obj) { if (ws && ws.readyState === WebSocket.OPEN) ws.send(JSON.stringify(obj)); }

// A lost connection must not look like a live flight: the HUD's values and the cue are cleared and
// a red overlay says so, also when the socket is open but no state frame came for 1.5 s.
let lastFrameAt = performance.now();
function setLost(lost, why) {
  if (lost === S.lost && !why) return;
  S.lost = lost;
  document.body.classList.toggle('lost', lost);
  $('lost').hidden = !lost;
  if (!lost) return;
  setText('lost-reason', why || '');
  setText('hud-link', 'LOST — retrying…');
  for (const id of ['hud-status', 'hud-clearance', 'hud-speed', 'hud-cycle', 'hud-t', 'hud-input']) setText(id, '—');
  $('hud-status').className = 'status';
  $('banner').hidden = true;
  document.body.classList.remove('correcting', 'fallback', 'braking');
}
setInterval(() => {
  if (S.connected && !(S.frame && S.frame.paused) && performance.now() - lastFrameAt > 1500)
    setLost(true, 'no state from the server for ' + ((performance.now() - lastFrameAt) / 1000).toFixed(1) + ' s');
}, 250);

// ---------------------------------------------------------------- input: keyboard + gamepad
// Stick deflection h in [-1, 1]^3: x forward, y left, z up (the server maps it to a_operator, Ch. 3).
const KEYS = { KeyW: [0, 1], KeyS: [0, -1], KeyA: [1, 1], KeyD: [1, -1], KeyR: [2, 1], KeyF: [2, -1] };
const held = new Set();
let pendingPresses = []; // {seq, t}: key presses waiting for the assisted command computed from them
let stopRequested = false;
let lastSent = 0;

function keyboardH() {
  const h = [0, 0, 0];
  for (const code of held) { const [axis, sign] = KEYS[code]; h[axis] += sign; }
  return h.map((v) => Math.max(-1, Math.min(1, v)));
}
// Sent on every change; repeated every 200 ms while the stick is off centre (the server zeroes an
// input older than 1 s). An idle page sends nothing, so it does not take control from another page.
function sendInput(force, stop = false) {
  const now = performance.now();
  if (!force && (now - lastSent < 200 || S.input.h.every((v) => v === 0))) return;
  lastSent = now;
  send({ type: 'input', h: S.input.h, seq: S.input.seq, source: S.input.source, stop });
}
function setInput(h, source, stop = false) {
  const changed = h.some((v, i) => Math.abs(v - S.input.h[i]) > 1e-3) || source !== S.input.source || stop;
  if (!changed) return false;
  S.input = { h, seq: S.input.seq + 1, source };
  sendInput(true, stop);
  return true;
}
// Keys always fly, wherever the focus is (a dropdown or button just clicked keeps it): the page's keys
// are taken in the capture phase, before a focused <select> can use them to change its value.
function typing(ev) { const t = ev.target; return t && t.tagName === 'INPUT' && /^(text|number|search)$/.test(t.type); }
const PAGE_KEYS = new Set([...Object.keys(KEYS), 'Space', 'KeyP', 'KeyN']);
window.addEventListener('keydown', (ev) => {
  if (typing(ev) || ev.ctrlKey || ev.metaKey || ev.altKey) return;
  if (PAGE_KEYS.has(ev.code)) ev.preventDefault();
  if (KEYS[ev.code]) {
    ev.preventDefault();
    if (ev.repeat || held.has(ev.code)) return;
    held.add(ev.code);
    if (setInput(keyboardH(), 'keyboard')) pendingPresses.push({ seq: S.input.seq, t: ev.timeStamp });
  } else if (ev.code === 'Space') { ev.preventDefault(); setInput(keyboardH(), 'keyboard', true); }
  else if (ev.code === 'KeyP' && !ev.repeat) togglePause();
  else if (ev.code === 'KeyN' && !ev.repeat) send({ type: 'reset' });
}, { capture: true });
window.addEventListener('keyup', (ev) => {
  if (!KEYS[ev.code]) return;
  ev.preventDefault();
  held.delete(ev.code);
  setInput(keyboardH(), 'keyboard');
});
window.addEventListener('blur', () => { held.clear(); setInput([0, 0, 0], 'keyboard'); });

const DEADZONE = 0.12;
function dead(v) { const a = Math.abs(v); return a < DEADZONE ? 0 : Math.sign(v) * (a - DEADZONE) / (1 - DEADZONE); }
let padButtons = [];
function pollGamepad() {
  const pads = navigator.getGamepads ? Array.from(navigator.getGamepads()).filter((p) => p) : [];
  const pad = pads.find((p) => p.mapping === 'standard') || pads[0] || null;
  S.gamepad = pad ? pad.id : null;
  if (!pad) return;
  // Standard mapping: axes 0/1 left stick (right, down positive), axes 2/3 right stick.
  const ax = (i) => (pad.axes.length > i ? dead(pad.axes[i]) : 0);
  const h = [-ax(1), -ax(0), -ax(3)];
  const pressed = (i) => !!(pad.buttons[i] && pad.buttons[i].pressed);
  const stop = pressed(0) && !padButtons[0];
  if (pressed(9) && !padButtons[9]) togglePause();
  padButtons = pad.buttons.map((b) => b.pressed);
  if (held.size > 0) return; // keys win while held
  const active = h.some((v) => v !== 0) || S.input.source === 'gamepad';
  if (active || stop) setInput(h, 'gamepad', stop);
}
function rumble(frame) {
  const pads = navigator.getGamepads ? Array.from(navigator.getGamepads()).filter((p) => p) : [];
  const pad = pads.find((p) => p.vibrationActuator) || null;
  if (!pad || !S.hello) return;
  const aMax = Math.hypot(...S.hello.limits.acceleration.upper);
  const mag = Math.min(1, norm(frame.a_corrective) / aMax);
  if (mag < 0.02) return;
  const now = performance.now();
  if (now - S.rumble.at < 80) return;
  S.rumble = { count: S.rumble.count + 1, last: mag, at: now };
  pad.vibrationActuator.playEffect('dual-rumble', { duration: 100, strongMagnitude: mag, weakMagnitude: 0.5 * mag })
    .catch(() => {});
}
let loopLast = performance.now();
setInterval(() => {
  const now = performance.now();
  S.loopLagMs = Math.max(S.loopLagMs * 0.98, now - loopLast - 16); // how late the page's event loop runs
  loopLast = now;
  pollGamepad();
  sendInput(false);
}, 16);

// ---------------------------------------------------------------- controls
function $(id) { return document.getElementById(id); }
function setText(id, text) { const e = $(id); if (e) e.textContent = text; }
function togglePause() { send({ type: 'pause', paused: !(S.frame && S.frame.paused) }); }
$('pause').onclick = togglePause;
$('reset').onclick = () => send({ type: 'reset' });
$('save').onclick = () => send({ type: 'save' });
$('load').onclick = () => send({ type: 'load', scenario: $('scenario').value });
// Switching the assistant off is deliberate: a confirmation, and the page says so in red while it is off.
$('method').onchange = () => {
  const sel = $('method');
  const value = sel.value;
  sel.blur();
  if (value === 'none' && !window.confirm('Switch the assistant OFF?\n\nNothing will keep the vehicle off the obstacles.')) {
    sel.value = S.hello ? S.hello.method : 'guarded';
    return;
  }
  send({ type: 'method', method: value });
};
$('mapping').onchange = () => { $('mapping').blur(); send({ type: 'mapping', mapping: $('mapping').value }); };
$('scenario').onchange = () => $('scenario').blur();
for (const b of document.querySelectorAll('#controls button')) b.addEventListener('click', () => b.blur());
const layers = {};
for (const box of document.querySelectorAll('#layers input[data-layer]')) {
  layers[box.dataset.layer] = box.checked;
  box.onchange = () => { layers[box.dataset.layer] = box.checked; applyLayers(); };
}

// ---------------------------------------------------------------- 3-D view
THREE.Object3D.DEFAULT_UP.set(0, 0, 1);
let renderer = null, scene, camera, controls;
const world = {};
// Software GL (SwiftShader, llvmpipe: no GPU, e.g. headless test browsers) is slow enough to stall the
// page's event loop, which delays input and state: draw without antialiasing, at lower resolution and
// at most every 100 ms there.
function glRendererName() {
  try {
    const gl = document.createElement('canvas').getContext('webgl2') || document.createElement('canvas').getContext('webgl');
    const ext = gl && gl.getExtension('WEBGL_debug_renderer_info');
    return gl ? String(gl.getParameter(ext ? ext.UNMASKED_RENDERER_WEBGL : gl.RENDERER)) : '';
  } catch { return ''; }
}
S.glRenderer = glRendererName();
S.softwareGl = /swiftshader|llvmpipe|software/i.test(S.glRenderer);
try {
  renderer = new THREE.WebGLRenderer({ antialias: !S.softwareGl, preserveDrawingBuffer: true });
  renderer.setPixelRatio(S.softwareGl ? 0.75 : Math.min(window.devicePixelRatio, 1.5));
  renderer.setSize(window.innerWidth, window.innerHeight);
  $('view').appendChild(renderer.domElement);
  S.webgl = true;
} catch (e) {
  renderer = null;
  setText('message', 'no WebGL in this browser: 3-D view off (HUD and input still work)');
}
scene = new THREE.Scene();
scene.background = new THREE.Color(0x101418);
camera = new THREE.PerspectiveCamera(55, window.innerWidth / window.innerHeight, 0.05, 200);
camera.position.set(-3, -3, 3);
if (renderer) {
  controls = new OrbitControls(camera, renderer.domElement);
  controls.enableKeys = false;
}
scene.add(new THREE.HemisphereLight(0xffffff, 0x334455, 1.6));
const sun = new THREE.DirectionalLight(0xffffff, 1.4);
sun.position.set(3, -5, 8);
scene.add(sun);
window.addEventListener('resize', () => {
  camera.aspect = window.innerWidth / window.innerHeight;
  camera.updateProjectionMatrix();
  if (renderer) renderer.setSize(window.innerWidth, window.innerHeight);
});

const v3 = (a) => new THREE.Vector3(a[0], a[1], a[2]);
const norm = (a) => Math.hypot(a[0], a[1], a[2]);
// 26 directions: the inflation P ⊕ B(r) drawn as the convex hull of the vertices moved by r along them.
const DIRS = [];
for (let x = -1; x <= 1; x++) for (let y = -1; y <= 1; y++) for (let z = -1; z <= 1; z++)
  if (x || y || z) DIRS.push(new THREE.Vector3(x, y, z).normalize());

function hullMesh(points, material) {
  try { return new THREE.Mesh(new ConvexGeometry(points), material); } catch { return new THREE.Group(); }
}

function onHello(h) {
  S.hello = h;
  for (const k of Object.keys(world)) { scene.remove(world[k]); }
  const fill = (sel, items, value) => {
    sel.innerHTML = '';
    for (const it of items) { const o = document.createElement('option'); o.value = o.textContent = it; sel.appendChild(o); }
    sel.value = value;
  };
  fill($('scenario'), h.scenarios, h.scenario.file);
  fill($('method'), h.methods, h.method);
  $('mapping').value = h.mapping;
  S.startP = null; S.maxTravel = 0; S.maxCorrective = 0; S.minClearance = Infinity; trail.length = 0;

  const r = h.radius + h.safety_distance;
  world.obstacles = new THREE.Group();
  world.inflation = new THREE.Group();
  world.obstacleGroups = [];
  const solid = new THREE.MeshStandardMaterial({ color: 0x8a96a3, roughness: 0.8 });
  const inflated = new THREE.MeshBasicMaterial({ color: 0xffa040, transparent: true, opacity: 0.12, depthWrite: false });
  for (const o of h.obstacles) {
    const pts = o.vertices.map(v3);
    const g = new THREE.Group();
    const mesh = hullMesh(pts, solid);
    g.add(mesh);
    if (mesh.geometry) g.add(new THREE.LineSegments(new THREE.EdgesGeometry(mesh.geometry),
      new THREE.LineBasicMaterial({ color: 0xd0d8e0 })));
    world.obstacles.add(g);
    const big = [];
    for (const p of pts) for (const d of DIRS) big.push(p.clone().addScaledVector(d, r));
    const gi = new THREE.Group();
    gi.add(hullMesh(big, inflated));
    world.inflation.add(gi);
    world.obstacleGroups.push([g, gi]);
  }
  const lo = v3(h.bounds.min), hi = v3(h.bounds.max);
  const size = Math.max(4, hi.x - lo.x + 4, hi.y - lo.y + 4);
  world.grid = new THREE.GridHelper(Math.ceil(size), Math.ceil(size), 0x3a4650, 0x222a31);
  world.grid.rotation.x = Math.PI / 2;
  world.grid.position.set((lo.x + hi.x) / 2, (lo.y + hi.y) / 2, 0);
  world.vehicle = new THREE.Mesh(new THREE.SphereGeometry(h.radius, 32, 16),
    new THREE.MeshStandardMaterial({ color: 0x3d8bff, roughness: 0.4 }));
  world.vehicle.position.copy(v3(h.initial));
  world.plan = new THREE.Line(lineGeometry(PLAN_CAPACITY), new THREE.LineBasicMaterial({ color: 0xff9a20 }));
  world.trail = new THREE.Line(lineGeometry(TRAIL), new THREE.LineBasicMaterial({ color: 0x5aa9ff }));
  world.plan.frustumCulled = false;
  world.trail.frustumCulled = false;
  world.planes = new THREE.Group();
  world.reach = new THREE.Group();
  world.rpi = new THREE.Group();
  world.arrows = new THREE.Group();
  world.aOperator = new THREE.ArrowHelper(new THREE.Vector3(1, 0, 0), new THREE.Vector3(), 0.01, 0x5aa9ff);
  world.aAssisted = new THREE.ArrowHelper(new THREE.Vector3(1, 0, 0), new THREE.Vector3(), 0.01, 0x40e070);
  world.aCorrective = new THREE.ArrowHelper(new THREE.Vector3(1, 0, 0), new THREE.Vector3(), 0.01, 0xff4040);
  world.arrows.add(world.aOperator, world.aAssisted, world.aCorrective);
  if (h.goal) {
    world.goal = new THREE.Mesh(new THREE.SphereGeometry(h.goal.tolerance, 16, 8),
      new THREE.MeshBasicMaterial({ color: 0x40e070, wireframe: true }));
    world.goal.position.copy(v3(h.goal.position));
  }
  for (const k of ['obstacles', 'inflation', 'grid', 'vehicle', 'plan', 'trail', 'planes', 'reach', 'rpi', 'arrows', 'goal'])
    if (world[k]) scene.add(world[k]);
  camera.position.copy(v3(h.initial)).add(new THREE.Vector3(-3.2, -2.2, 2.4));
  if (controls) { controls.target.copy(v3(h.initial)); controls.update(); }
  applyLayers();
}

function applyLayers() {
  for (const k of ['obstacles', 'inflation', 'plan', 'planes', 'reach', 'rpi', 'arrows', 'trail'])
    if (world[k]) world[k].visible = layers[k] !== false;
}

const planeGeometry = new THREE.PlaneGeometry(1.6, 1.6);
const planeMaterial = new THREE.MeshBasicMaterial({ color: 0x40e070, transparent: true, opacity: 0.22,
  side: THREE.DoubleSide, depthWrite: false });
const sphereGeometry = new THREE.SphereGeometry(1, 20, 12);
const reachMaterial = new THREE.MeshBasicMaterial({ color: 0xb070ff, wireframe: true, transparent: true, opacity: 0.35 });
const rpiMaterial = new THREE.MeshBasicMaterial({ color: 0x40d0d0, wireframe: true, transparent: true, opacity: 0.35 });
function pool(group, n, make) {
  while (group.children.length < n) group.add(make());
  group.children.forEach((c, i) => { c.visible = i < n; });
  return group.children;
}
function setArrow(arrow, origin, a, scale) {
  const len = norm(a) * scale;
  arrow.visible = len > 1e-3;
  if (!arrow.visible) return;
  arrow.position.copy(origin);
  arrow.setDirection(v3(a).normalize());
  arrow.setLength(len, Math.min(0.15, 0.4 * len), Math.min(0.08, 0.25 * len));
}
// Lines keep one buffer of fixed capacity and draw a range of it (setFromPoints on a geometry sized by
// the first frame would leave later, longer lines undrawn and warn on every frame).
const TRAIL = 900, PLAN_CAPACITY = 512;
function lineGeometry(capacity) {
  const g = new THREE.BufferGeometry();
  const attr = new THREE.BufferAttribute(new Float32Array(3 * capacity), 3);
  attr.setUsage(THREE.DynamicDrawUsage);
  g.setAttribute('position', attr);
  g.setDrawRange(0, 0);
  return g;
}
function setLine(line, points) {
  let attr = line.geometry.getAttribute('position');
  if (points.length > attr.count) { line.geometry.dispose(); line.geometry = lineGeometry(2 * points.length); attr = line.geometry.getAttribute('position'); }
  for (let i = 0; i < points.length; i++) attr.setXYZ(i, points[i][0], points[i][1], points[i][2]);
  attr.needsUpdate = true;
  line.geometry.setDrawRange(0, points.length);
  line.userData.points = points.length;
}
// What the GPU is asked to draw of a line (the e2e test reads it): the draw range, the buffer's
// capacity and the last point drawn.
function lineBuffer(line) {
  const attr = line.geometry.getAttribute('position'), n = line.geometry.drawRange.count;
  return { drawn: n, capacity: attr.count, visible: line.visible,
    last: n > 0 ? [attr.getX(n - 1), attr.getY(n - 1), attr.getZ(n - 1)] : null };
}
const trail = [];
function drawFrame(f) {
  if (!world.vehicle) return;
  const p = v3(f.p);
  world.vehicle.position.copy(p);
  const colors = { inactive: 0x3d8bff, monitoring: 0x3d8bff, limited: 0x7a9cff, correcting: 0xffb020,
    fallback: 0xff6a3d, braking: 0xff3030 };
  world.vehicle.material.color.setHex(colors[f.hud_status] || 0x3d8bff);
  if (f.obstacle_offsets && world.obstacleGroups) {
    f.obstacle_offsets.forEach((d, i) => { for (const g of world.obstacleGroups[i] || []) g.position.copy(v3(d)); });
  }
  setLine(world.plan, f.plan);
  trail.push(f.p);
  if (trail.length > TRAIL) trail.shift();
  setLine(world.trail, trail);
  S.drawn = { trail: world.trail.userData.points, plan: world.plan.userData.points };
  S.lineBuffers = () => ({ trail: lineBuffer(world.trail), plan: lineBuffer(world.plan) });
  const planes = pool(world.planes, f.planes.length, () => new THREE.Mesh(planeGeometry, planeMaterial));
  f.planes.forEach((pl, i) => {
    const a = v3(pl.a);
    const q = p.clone().addScaledVector(a, pl.b - a.dot(p)); // the vehicle projected onto a·x = b
    planes[i].position.copy(q);
    planes[i].quaternion.setFromUnitVectors(new THREE.Vector3(0, 0, 1), a);
  });
  const place = (group, sets, material) => {
    const meshes = pool(group, sets.length, () => new THREE.Mesh(sphereGeometry, material));
    sets.forEach((e, i) => {
      const L = e.L;
      meshes[i].matrixAutoUpdate = false;
      meshes[i].matrix.set(L[0], L[1], L[2], e.c[0], L[3], L[4], L[5], e.c[1], L[6], L[7], L[8], e.c[2], 0, 0, 0, 1);
    });
  };
  place(world.reach, f.reach, reachMaterial);
  place(world.rpi, f.rpi, rpiMaterial);
  const top = p.clone().add(new THREE.Vector3(0, 0, 0));
  setArrow(world.aOperator, top, f.a_operator, 0.45);
  setArrow(world.aAssisted, top, f.a_assisted, 0.45);
  setArrow(world.aCorrective, top, f.a_corrective, 0.45);
  if (controls && $('follow').checked) {
    const delta = p.clone().sub(controls.target);
    controls.target.add(delta);
    camera.position.add(delta);
  }
}

// ---------------------------------------------------------------- HUD, cue, chart
const HISTORY = 300;
const history = [];
function onState(f) {
  S.frame = f;
  S.frames += 1;
  lastFrameAt = performance.now();
  if (S.lost) setLost(false);
  setText('hud-link', 'connected');
  S.statusCounts[f.status] = (S.statusCounts[f.status] || 0) + 1;
  if (!S.startP) S.startP = f.p;
  S.maxTravel = Math.max(S.maxTravel, Math.hypot(f.p[0] - S.startP[0], f.p[1] - S.startP[1], f.p[2] - S.startP[2]));
  S.maxCorrective = Math.max(S.maxCorrective, norm(f.a_corrective));
  if (f.clearance_min !== null) S.minClearance = Math.min(S.minClearance, f.clearance_min);
  const now = performance.now();
  // Key press → the frame with the assisted command computed from it; split at the server's clock
  // (same machine: performance.timeOrigin + now() and the server's wall clock agree to ~1 ms).
  pendingPresses = pendingPresses.filter((press) => {
    if (f.input_seq < press.seq) return true;
    S.latencies.push(now - press.t);
    const unix = (t) => performance.timeOrigin + t;
    S.latencyParts.push({ to_server: f.input_received_unix_ms - unix(press.t),
      in_server: f.frame_unix_ms - f.input_received_unix_ms, to_page: unix(now) - f.frame_unix_ms });
    return false;
  });
  setText('hud-method', (f.method === 'none' ? 'none — ASSISTANT OFF' : f.method) + (f.paused ? ' (paused)' : ''));
  S.assistOff = f.method === 'none';
  document.body.classList.toggle('assist-off', S.assistOff);
  $('off-banner').hidden = !S.assistOff;
  const st = $('hud-status');
  // The QP ran but left the command as it was: the assistant is watching, not correcting.
  st.textContent = f.hud_status === f.status ? f.status
    : f.hud_status === 'inactive' && f.status === 'correcting' ? 'watching (command unchanged)'
    : `${f.hud_status} (${f.status})`;
  st.className = 'status ' + f.hud_status;
  setText('hud-clearance', f.clearance === null ? '∞ (no obstacle)' : f.clearance.toFixed(3) + ' m');
  setText('hud-speed', f.speed.toFixed(2) + ' m/s');
  setText('hud-cycle', f.cycle_us.toFixed(0) + ' µs' + (f.overruns ? ` (${f.overruns} late)` : ''));
  setText('hud-t', f.t.toFixed(1) + ' s');
  setText('hud-input', `${f.source} [${f.handle.map((v) => v.toFixed(2)).join(', ')}] ${f.mapping}`);
  if (S.latencies.length) {
    const sorted = [...S.latencies].sort((a, b) => a - b);
    setText('hud-latency', sorted[Math.floor(sorted.length / 2)].toFixed(0) + ' ms median');
  }
  // The cue: whenever an obstacle makes the assistant change the command (or fall back / brake). A
  // limit clip (status limited: only the velocity / input limits, nothing in reach) is shown apart;
  // monitoring (obstacles near, the command passes through) shows nothing.
  const obstacle = f.hud_status === 'correcting' || f.hud_status === 'fallback' || f.hud_status === 'braking';
  const intervening = obstacle && (norm(f.a_corrective) > 0.02 || f.hud_status !== 'correcting');
  const limited = f.hud_status === 'limited';
  document.body.classList.toggle('correcting', intervening && f.hud_status === 'correcting');
  document.body.classList.toggle('fallback', f.hud_status === 'fallback');
  document.body.classList.toggle('braking', f.hud_status === 'braking');
  document.body.classList.toggle('limited', limited);
  const banner = $('banner');
  banner.hidden = !intervening && !limited;
  banner.textContent = limited ? 'SPEED LIMIT' : f.hud_status === 'correcting' ? 'ASSISTANT CORRECTING'
    : f.hud_status === 'fallback' ? 'ASSISTANT FALLBACK' : 'ASSISTANT BRAKING';
  history.push([f.a_operator, f.a_corrective]);
  if (history.length > HISTORY) history.shift();
  drawFrame(f);
  rumble(f);
  dirty = true;
}

const chart = $('chart').getContext('2d');
function drawChart() {
  const W = chart.canvas.width, H = chart.canvas.height;
  chart.clearRect(0, 0, W, H);
  const lane = H / 3;
  const aMax = S.hello ? S.hello.limits.acceleration.upper : [2, 2, 2];
  for (let axis = 0; axis < 3; axis++) {
    const mid = lane * axis + lane / 2;
    chart.strokeStyle = '#2c3640';
    chart.beginPath(); chart.moveTo(0, mid); chart.lineTo(W, mid); chart.stroke();
    chart.fillStyle = '#8fa3b3';
    chart.fillText('xyz'[axis], 4, lane * axis + 12);
    for (const [which, color] of [[0, '#5aa9ff'], [1, '#ff5a5a']]) {
      chart.strokeStyle = color;
      chart.beginPath();
      history.forEach((sample, i) => {
        const x = (W * i) / (HISTORY - 1);
        const y = mid - (sample[which][axis] / (aMax[axis] || 1)) * (lane / 2 - 3);
        if (i === 0) chart.moveTo(x, y); else chart.lineTo(x, y);
      });
      chart.stroke();
    }
  }
}

// Drawing happens only when something changed (a new state frame, the camera moved): the page must
// stay responsive to input on slow (software-rendered) graphics too. S.renderMs: the last draw time.
let dirty = true;
let lastDraw = 0;
if (controls) controls.addEventListener('change', () => { dirty = true; });
function animate() {
  requestAnimationFrame(animate);
  pollGamepad();
  if (!dirty) return;
  const start = performance.now();
  if (S.softwareGl && start - lastDraw < 100) return;
  lastDraw = start;
  dirty = false;
  const t0 = performance.now();
  drawChart();
  if (renderer && !S.noRender) { if (controls) controls.update(); renderer.render(scene, camera); }
  S.renderMs = performance.now() - t0;
}
connect();
animate();
