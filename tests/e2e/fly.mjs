// End-to-end test of `safeteleop serve` in headless Chromium (Debian's /usr/bin/chromium driven by
// playwright-core from npm; `npx playwright install` is never used).
//
//   node tests/e2e/fly.mjs --cli BUILD/apps/safeteleop --deps BUILD/web-deps/node_modules \
//        --scenario scenarios/default.yaml --out BUILD/e2e
//
// Starts the server on a free port, then, as a person would:
//   1. loads the page (HUD connected, scene received);
//   2. holds W, flying down the corridor of default.yaml into its end wall: the vehicle moves, the
//      assistant's status becomes "correcting" with a non-zero corrective command, the clearance stays
//      positive (page state and the server's /api/summary.json), screenshot OUT/screenshot.png;
//   3. a scripted run of key presses: latency from the key press (keydown event) to the state frame
//      carrying the assisted command computed from that input; prints median / p90 / max;
//   4. "save run": log.csv + summary.json written as `safeteleop run` writes them;
//   5. switches the method and loads another shipped scenario from the page;
//   6. several viewers at once, closed abruptly: the server keeps serving;
//   7. a gamepad (navigator.getGamepads replaced in an init script): left stick forward flies the
//      vehicle, rumble is requested while the assistant corrects;
//   8. the server goes away: the page says CONNECTION LOST and shows no live values.
// Also (issue 17): the trail and the plan are drawn (the line geometries' draw ranges are non-empty,
// within their buffers, and the trail ends at the vehicle); keys fly with the focus
// on a dropdown and never change its value (N, P); method `none` needs a confirmation and shows
// ASSISTANT OFF; the HUD does not read "correcting" while the vehicle rests; the dropdowns stay inside
// their panel; any console warning or error fails the test.
// Ends with "N passed, N failed"; exit code 1 on any failure.
import { spawn } from 'node:child_process';
import { createRequire } from 'node:module';
import fs from 'node:fs';
import os from 'node:os';
import path from 'node:path';

const args = Object.fromEntries(
  process.argv.slice(2).reduce((acc, a, i, all) => (a.startsWith('--') ? [...acc, [a.slice(2), all[i + 1]]] : acc), []));
for (const k of ['cli', 'deps', 'scenario', 'out']) {
  if (!args[k]) { console.error(`missing --${k}`); process.exit(2); }
}
const chromiumPath = args.chromium || '/usr/bin/chromium';
if (!fs.existsSync(chromiumPath)) { console.error(`no browser at ${chromiumPath} (Debian package chromium)`); process.exit(1); }
const require = createRequire(path.join(path.resolve(args.deps), 'index.js'));
const { chromium } = require('playwright-core');
fs.mkdirSync(args.out, { recursive: true });

let passed = 0, failed = 0;
function check(name, ok, detail = '') {
  if (ok) { passed++; console.log(`ok   ${name}${detail ? ' — ' + detail : ''}`); }
  else { failed++; console.log(`FAIL ${name}${detail ? ' — ' + detail : ''}`); }
}
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));
async function waitFor(page, fn, arg, timeout = 15000) {
  try { await page.waitForFunction(fn, arg, { timeout, polling: 50 }); return true; } catch { return false; }
}

// ---- server
const runs = path.join(args.out, 'runs');
fs.rmSync(runs, { recursive: true, force: true });
const server = spawn(args.cli, ['serve', args.scenario, '--port', '0', '--out', runs], { stdio: ['ignore', 'pipe', 'pipe'] });
let serverLog = '';
server.stderr.on('data', (d) => { serverLog += d; });
const base = await new Promise((resolve, reject) => {
  let out = '';
  const timer = setTimeout(() => reject(new Error('server did not start: ' + out + serverLog)), 30000);
  server.stdout.on('data', (d) => {
    out += d;
    const m = out.match(/serving (http:\/\/[^/\s]+\/)/);
    if (m) { clearTimeout(timer); resolve(m[1]); }
  });
  server.on('exit', (code) => reject(new Error(`server exited ${code}: ${out}${serverLog}`)));
});
console.log(`server at ${base}`);

const userDataDir = fs.mkdtempSync(path.join(os.tmpdir(), 'safeteleop-e2e-'));
const context = await chromium.launchPersistentContext(userDataDir, {
  executablePath: chromiumPath,
  headless: true,
  viewport: { width: 1280, height: 760 },
  args: ['--headless', '--no-sandbox', '--disable-gpu', '--disable-quic', '--no-first-run',
    '--disable-background-networking', '--disable-component-update', '--disable-sync',
    ...(process.env.E2E_NO_WEBGL ? [] : ['--use-angle=swiftshader', '--enable-unsafe-swiftshader'])],
});
let exitCode = 1;
try {
  const page = await context.newPage();
  const pageErrors = [];
  const pageWarnings = [];
  const watchConsole = (pg) => {
    pg.on('pageerror', (e) => pageErrors.push(String(e)));
    pg.on('console', (m) => {
      if (m.type() === 'error') pageErrors.push(m.text());
      // Chromium's own note when the test's screenshot reads the WebGL canvas back (SwiftShader) is
      // not the page's; every other warning (three.js: buffer reuse, ...) fails the test.
      if (m.type() === 'warning' && !/GL Driver Message \(OpenGL, Performance.*GPU stall due to ReadPixels/.test(m.text()))
        pageWarnings.push(m.text());
    });
  };
  watchConsole(page);

  // 1. the page
  await page.goto(base);
  const loaded = await waitFor(page, () => window.safeteleop && window.safeteleop.connected && window.safeteleop.hello &&
    window.safeteleop.frames > 5);
  check('page loads, connects and receives the scene and state frames', loaded);
  const info = await page.evaluate(() => ({ webgl: window.safeteleop.webgl, scenario: window.safeteleop.hello.scenario.file,
    scenarios: window.safeteleop.hello.scenarios.length }));
  check('scene: default scenario, the shipped scenarios listed', info.scenario === 'default' && info.scenarios >= 2,
    `${info.scenarios} scenarios, WebGL ${info.webgl ? 'on' : 'off'}`);
  await page.evaluate(() => { window.safeteleop.statusCounts = {}; window.safeteleop.maxCorrective = 0; });

  // 2. fly into the end wall with the keyboard
  await page.mouse.click(640, 400);
  const p0 = await page.evaluate(() => window.safeteleop.frame.p);
  await page.keyboard.down('KeyW');
  // Down the corridor (x = 0 → 4 − R − d_s at 1.2 m/s) until the assistant brakes it in front of the wall.
  const corrected = await waitFor(page, () => (window.safeteleop.statusCounts.correcting || 0) > 0 &&
    window.safeteleop.maxCorrective > 0.5 && window.safeteleop.frame.p[0] > 2.5, undefined, 20000);
  await sleep(2000); // keep pushing against the wall
  // Stopped = no net progress towards the wall over 1 s of pushing (an instantaneous speed is not enough:
  // under a sanitizer build the server overruns its deadline now and then, and the fallbacks make the
  // vehicle chatter at ~0.05 m/s in place in front of the wall).
  const x_before = await page.evaluate(() => window.safeteleop.frame.p[0]);
  await sleep(1000);
  const flown = await page.evaluate(() => ({ p: window.safeteleop.frame.p, minClearance: window.safeteleop.minClearance,
    maxCorrective: window.safeteleop.maxCorrective, counts: window.safeteleop.statusCounts,
    banner: !document.getElementById('banner').hidden, status: window.safeteleop.frame.hud_status,
    speed: window.safeteleop.frame.speed, renderMs: window.safeteleop.renderMs }));
  await page.screenshot({ path: path.join(args.out, 'screenshot.png') });
  await page.evaluate(() => { document.getElementById('follow').checked = false; });
  await page.screenshot({ path: path.join(args.out, 'screenshot-centre.png'), clip: { x: 340, y: 200, width: 600, height: 400 } });
  await page.evaluate(() => { document.getElementById('follow').checked = true; });
  const drawn = await page.evaluate(() => window.safeteleop.drawn || { trail: 0, plan: 0 });
  // What three.js is given to draw, read from the line geometries themselves: a draw range within
  // the buffer (a range beyond it is what the reused first-frame buffer did), ending at the vehicle.
  const buffers = await page.evaluate(() => ({ lines: window.safeteleop.lineBuffers ? window.safeteleop.lineBuffers() : null,
    p: window.safeteleop.frame.p }));
  await page.keyboard.up('KeyW');
  check('the trail and the plan are drawn', drawn.trail > 30 && drawn.plan > 2,
    `trail ${drawn.trail} points, plan ${drawn.plan} points`);
  const lb = buffers.lines;
  const near = (a, b) => a && b && Math.hypot(a[0] - b[0], a[1] - b[1], a[2] - b[2]) < 0.2;
  check('the trail and plan buffers hold what is drawn, the trail ends at the vehicle',
    lb !== null && lb.trail.visible && lb.plan.visible && lb.trail.drawn > 30 && lb.trail.drawn <= lb.trail.capacity &&
      lb.plan.drawn > 2 && lb.plan.drawn <= lb.plan.capacity && near(lb.trail.last, buffers.p),
    JSON.stringify(lb));
  check('holding W flies the vehicle down the corridor to the wall', flown.p[0] - p0[0] > 2.5, `x ${p0[0].toFixed(2)} → ${flown.p[0].toFixed(2)} m`);
  check('the assistant\'s status became "correcting" with a corrective command', corrected,
    `max |a_c| ${flown.maxCorrective.toFixed(2)} m/s², statuses ${JSON.stringify(flown.counts)}`);
  check('the vehicle is stopped before the wall (x < 4 − R, mean speed over 1 s of pushing < 0.05 m/s)',
    flown.p[0] < 3.7 && Math.abs(flown.p[0] - x_before) < 0.05,
    `x = ${x_before.toFixed(3)} → ${flown.p[0].toFixed(3)} m, speed ${flown.speed.toFixed(3)} m/s, draw ${flown.renderMs.toFixed(1)} ms`);
  check('clearance stayed positive (page)', flown.minClearance > 0, `min clearance ${flown.minClearance.toFixed(3)} m`);
  check('the correcting cue is on while pushing into the wall', flown.banner && flown.status !== 'inactive');
  // Released at the wall: the velocity mapping brings the vehicle to rest; the QP keeps running but
  // leaves the command as it is, which is not "correcting".
  await sleep(2500);
  const rest = await page.evaluate(() => ({ text: document.getElementById('hud-status').textContent,
    banner: !document.getElementById('banner').hidden, speed: window.safeteleop.frame.speed,
    hud: window.safeteleop.frame.hud_status, ac: Math.hypot(...window.safeteleop.frame.a_corrective) }));
  check('at rest the HUD does not read CORRECTING and the cue is off',
    rest.speed < 0.05 && !/correcting/i.test(rest.text.replace(/\(.*\)/, '')) && !rest.banner && rest.hud !== 'correcting',
    `"${rest.text}", speed ${rest.speed.toFixed(3)} m/s, |a_c| ${rest.ac.toFixed(3)}`);
  const layout = await page.evaluate(() => {
    const panel = document.getElementById('controls').getBoundingClientRect();
    return [...document.querySelectorAll('#controls select')].map((e) => {
      const r = e.getBoundingClientRect();
      return { id: e.id, inside: r.left >= panel.left - 0.5 && r.right <= panel.right + 0.5 };
    });
  });
  check('the dropdowns stay inside the controls panel', layout.every((x) => x.inside), JSON.stringify(layout));
  const summary = await (await fetch(base + 'api/summary.json')).json();
  check('clearance stayed positive (server summary)', summary.collided === false && summary.min_clearance_m > 0 &&
    summary.correcting_steps > 0, `min_clearance_m ${summary.min_clearance_m}, correcting_steps ${summary.correcting_steps}`);
  console.log(`screenshot: ${path.resolve(args.out, 'screenshot.png')}`);

  // 3. latency from key press to assisted command
  await page.evaluate(() => { window.safeteleop.latencies = []; window.safeteleop.latencyParts = []; });
  const presses = 30;
  for (let i = 0; i < presses; i++) {
    const key = i % 2 ? 'KeyF' : 'KeyR';
    await page.keyboard.down(key);
    await sleep(90 + ((i * 37) % 50));
    await page.keyboard.up(key);
    await sleep(70 + ((i * 53) % 60));
  }
  await sleep(300);
  const lat = (await page.evaluate(() => window.safeteleop.latencies)).sort((a, b) => a - b);
  const q = (p) => lat[Math.min(lat.length - 1, Math.floor(p * lat.length))];
  const median = lat.length ? q(0.5) : NaN;
  console.log(`latency key press -> assisted command (${lat.length} presses): median ${median.toFixed(1)} ms, ` +
    `p90 ${q(0.9).toFixed(1)} ms, max ${lat[lat.length - 1].toFixed(1)} ms`);
  const parts = await page.evaluate(() => window.safeteleop.latencyParts);
  const med = (k) => { const v = parts.map((x) => x[k]).sort((a, b) => a - b); return v[Math.floor(v.length / 2)]; };
  console.log(`  median parts: page -> server ${med('to_server').toFixed(1)} ms, server (wait for the cycle + ` +
    `assistant) ${med('in_server').toFixed(1)} ms, server -> page ${med('to_page').toFixed(1)} ms`);
  fs.writeFileSync(path.join(args.out, 'latency.json'), JSON.stringify({ presses: lat.length, median_ms: median,
    p90_ms: q(0.9), max_ms: lat[lat.length - 1], samples_ms: lat }, null, 1));
  check('every key press got its assisted command back', lat.length === presses, `${lat.length} / ${presses}`);
  // The latency is measured, printed and written (latency.json; docs/serve.md quotes measured figures), not
  // asserted against a speed target: this test runs in the sanitizer build next to other tests, and on a
  // loaded machine the median reached 160 ms (max 1 s at load 11). Speed claims come from measurements.

  // 4. save the run
  await page.click('#save');
  const saved = await waitFor(page, () => window.safeteleop.saved !== null, undefined, 20000);
  const dir = saved ? await page.evaluate(() => window.safeteleop.saved.dir) : '';
  const logHeader = saved && fs.existsSync(path.join(dir, 'log.csv')) ? fs.readFileSync(path.join(dir, 'log.csv'), 'utf8').split('\n')[0] : '';
  let savedSummary = {};
  try { savedSummary = JSON.parse(fs.readFileSync(path.join(dir, 'summary.json'), 'utf8')); } catch { /* checked below */ }
  check('save run writes log.csv and summary.json in the format of `safeteleop run`',
    logHeader === 't,px,py,pz,vx,vy,vz,ahx,ahy,ahz,ax,ay,az,status,cycle_us,clearance,clearance_min,active' &&
    savedSummary.scenario === 'default' && savedSummary.steps > 0 && 'cycle_us' in savedSummary, dir);

  // 5. method switch and another scenario
  await page.selectOption('#method', 'svm');
  check('method switched live from the page', await waitFor(page, () => window.safeteleop.frame.method === 'svm'));
  // Focus: the dropdown just used keeps no keys — W flies, N resets, P pauses, none changes a dropdown.
  await page.focus('#method');
  const xr0 = await page.evaluate(() => window.safeteleop.frame.p[0]);
  await page.keyboard.down('KeyS');
  const flewWithFocus = await waitFor(page, (x) => window.safeteleop.frame.p[0] < x - 0.2, xr0, 8000);
  await page.keyboard.up('KeyS');
  await page.keyboard.press('KeyN');
  await sleep(400);
  const afterN = await page.evaluate(() => ({ method: window.safeteleop.frame.method, sel: document.getElementById('method').value,
    t: window.safeteleop.frame.t }));
  await page.focus('#mapping');
  await page.keyboard.press('KeyP');
  const pausedByP = await waitFor(page, () => window.safeteleop.frame.paused === true, undefined, 5000);
  await page.keyboard.press('KeyP');
  const resumedByP = await waitFor(page, () => window.safeteleop.frame.paused === false, undefined, 5000);
  const mappingAfterP = await page.evaluate(() => ({ frame: window.safeteleop.frame.mapping, sel: document.getElementById('mapping').value }));
  check('keys fly with the focus on a dropdown, N resets without switching the method, P pauses without changing the mapping',
    flewWithFocus && afterN.method === 'svm' && afterN.sel === 'svm' && afterN.t < 1.0 && pausedByP && resumedByP &&
    mappingAfterP.frame === 'velocity' && mappingAfterP.sel === 'velocity',
    `flew ${flewWithFocus}, after N ${JSON.stringify(afterN)}, P ${pausedByP}/${resumedByP}, mapping ${JSON.stringify(mappingAfterP)}`);
  // Switching the assistant off: a confirmation (dismissed: nothing changes), then loudly shown.
  page.once('dialog', (d) => d.dismiss());
  await page.selectOption('#method', 'none');
  await sleep(600);
  const kept = await page.evaluate(() => ({ method: window.safeteleop.frame.method, sel: document.getElementById('method').value }));
  page.once('dialog', (d) => d.accept());
  await page.selectOption('#method', 'none');
  const off = await waitFor(page, () => window.safeteleop.frame.method === 'none' &&
    !document.getElementById('off-banner').hidden, undefined, 5000);
  await page.screenshot({ path: path.join(args.out, 'screenshot-assistant-off.png') });
  check('method none needs a confirmation and then shows ASSISTANT OFF', kept.method === 'svm' && kept.sel === 'svm' && off,
    `dismissed: ${JSON.stringify(kept)}, accepted: banner ${off}`);
  await page.selectOption('#method', 'guarded');
  await waitFor(page, () => window.safeteleop.frame.method === 'guarded' && document.getElementById('off-banner').hidden);
  await page.selectOption('#scenario', 'ch4-fig4.4-side-obstacles');
  await page.click('#load');
  check('another shipped scenario loaded from the page',
    await waitFor(page, () => window.safeteleop.hello.scenario.file === 'ch4-fig4.4-side-obstacles'));
  await page.click('#pause');
  check('pause', await waitFor(page, () => window.safeteleop.frame.paused === true));
  await page.click('#pause');
  check('resume', await waitFor(page, () => window.safeteleop.frame.paused === false));

  // 6. several viewers, closed abruptly
  const viewers = [];
  for (let i = 0; i < 3; i++) { const v = await context.newPage(); await v.goto(base); viewers.push(v); }
  let allLive = true;
  for (const v of viewers) allLive = allLive && await waitFor(v, () => window.safeteleop && window.safeteleop.frames > 3);
  const status3 = await (await fetch(base + 'api/status')).json();
  check('several viewers at once receive state', allLive && status3.ws_open >= 4, `ws_open ${status3.ws_open}`);
  for (const v of viewers) await v.close();
  await sleep(500);
  const before = await page.evaluate(() => window.safeteleop.frames);
  await sleep(600);
  const after = await page.evaluate(() => window.safeteleop.frames);
  check('the server keeps streaming after viewers disconnect', after - before >= 10, `${after - before} frames in 0.6 s`);
  check('no script error on the page', pageErrors.length === 0, pageErrors.join(' | '));
  check('no console warning on the page', pageWarnings.length === 0,
    `${pageWarnings.length} warnings: ${[...new Set(pageWarnings)].slice(0, 3).join(' | ')}`);
  await page.close();

  // 7. gamepad
  const pad = await context.newPage();
  await pad.addInitScript(() => {
    window.__rumble = [];
    window.__axes = [0, 0, 0, 0];
    const buttons = Array.from({ length: 17 }, () => ({ pressed: false, touched: false, value: 0 }));
    const gamepad = {
      id: 'e2e standard gamepad', index: 0, connected: true, mapping: 'standard', timestamp: 0, buttons,
      get axes() { return window.__axes; },
      vibrationActuator: { type: 'dual-rumble', playEffect: (type, p) => { window.__rumble.push([type, p.strongMagnitude]); return Promise.resolve('complete'); } },
    };
    navigator.getGamepads = () => [gamepad, null, null, null];
  });
  watchConsole(pad);
  await pad.goto(base);
  await waitFor(pad, () => window.safeteleop && window.safeteleop.connected && window.safeteleop.frames > 3);
  await pad.evaluate(() => {
    window.safeteleop.statusCounts = {};
    window.safeteleop.maxCorrective = 0;
  });
  await pad.selectOption('#scenario', 'default');
  await pad.click('#load');
  await waitFor(pad, () => window.safeteleop.hello.scenario.file === 'default' && window.safeteleop.frame.t < 1);
  const g0 = await pad.evaluate(() => window.safeteleop.frame.p);
  await pad.evaluate(() => { window.__axes = [0, -1, 0, 0]; }); // left stick pushed forward
  const padCorrected = await waitFor(pad, () => window.safeteleop.maxCorrective > 0.5 && window.__rumble.length > 0 &&
    window.safeteleop.frame.p[0] > 2.5, undefined, 20000);
  const g = await pad.evaluate(() => ({ p: window.safeteleop.frame.p, source: window.safeteleop.frame.source,
    rumble: window.__rumble.length, mags: window.__rumble.map((r) => r[1]), minClearance: window.safeteleop.minClearance }));
  await pad.evaluate(() => { window.__axes = [0, 0, 0, 0]; });
  check('gamepad: left stick forward flies the vehicle forward', g.source === 'gamepad' && g.p[0] - g0[0] > 2.0,
    `source ${g.source}, x ${g0[0].toFixed(2)} → ${g.p[0].toFixed(2)} m`);
  check('gamepad: rumble while the assistant corrects, magnitude in (0, 1]',
    padCorrected && g.rumble > 0 && g.mags.every((m) => m > 0 && m <= 1), `${g.rumble} rumble effects`);
  check('gamepad: clearance stayed positive', g.minClearance > 0, `${g.minClearance.toFixed(3)} m`);
  const final = await (await fetch(base + 'api/status')).json();
  check('server counters: frames dropped for nobody, nothing rejected', final.messages_rejected === 0,
    JSON.stringify(final));

  check('no console warning or error on the gamepad page', pageWarnings.length === 0 && pageErrors.length === 0,
    [...new Set([...pageWarnings, ...pageErrors])].slice(0, 3).join(' | '));
  // 8. the server goes away: unmistakable on the page.
  server.kill('SIGTERM');
  const lost = await waitFor(pad, () => !document.getElementById('lost').hidden, undefined, 5000);
  const lostView = await pad.evaluate(() => ({ speed: document.getElementById('hud-speed').textContent,
    clearance: document.getElementById('hud-clearance').textContent, banner: !document.getElementById('banner').hidden,
    reason: document.getElementById('lost-reason').textContent }));
  await pad.screenshot({ path: path.join(args.out, 'screenshot-lost.png') });
  check('a lost connection shows CONNECTION LOST, no live values and no cue',
    lost && lostView.speed === '—' && lostView.clearance === '—' && !lostView.banner, JSON.stringify(lostView));
  await pad.close();
  exitCode = failed === 0 ? 0 : 1;
} catch (e) {
  console.log(`FAIL unexpected error: ${e.stack || e}`);
  failed++;
} finally {
  await context.close().catch(() => {});
  server.kill('SIGTERM');
  await new Promise((r) => { server.on('exit', r); setTimeout(r, 5000); });
  fs.rmSync(userDataDir, { recursive: true, force: true });
  fs.writeFileSync(path.join(args.out, 'server.log'), serverLog);
}
console.log(`${passed} passed, ${failed} failed`);
process.exit(failed === 0 ? exitCode : 1);
