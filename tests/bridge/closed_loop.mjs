// The whole chain over real sockets (ctest bridge.closed_loop): `safeteleop sim-vehicle` + `safeteleop bridge` + a
// scripted pilot that is node-mavlink (npm, an independent MAVLink implementation) sending MANUAL_CONTROL full
// forward into a wall, as a ground station does. Checks:
//   1. the vehicle stops before the wall, as `safeteleop run` does on the same scenario (no collision, the final
//      positions within 0.15 m of each other);
//   2. node-mavlink decodes every datagram the bridge sends (heartbeats and setpoints, CRC checked) and the
//      setpoints are acceleration-only (type_mask 0x0C3F, LOCAL_NED);
//   3. killing `sim-vehicle` mid-flight: the bridge reports the loss within 3 cycles and stops acting on state
//      (state_stale rows, zero-velocity setpoints), then resumes when a new `sim-vehicle` answers.
//   node closed_loop.mjs --deps NODE_MODULES --cli SAFETELEOP --scenario WALL.yaml --out DIR
import { createRequire } from 'node:module';
import { spawnSync } from 'node:child_process';
import { mkdirSync, readFileSync, rmSync, writeFileSync } from 'node:fs';
import dgram from 'node:dgram';
import path from 'node:path';
import { checker, csv, sleep, spawnLogged } from './chain.mjs';

const args = process.argv.slice(2);
const opt = (name) => args[args.indexOf(name) + 1];
const deps = path.resolve(opt('--deps'));
const cli = opt('--cli');
const scenario = path.resolve(opt('--scenario'));
const out = path.resolve(opt('--out'));
const require = createRequire(path.join(deps, 'node-mavlink', 'package.json'));
const mav = require(path.join(deps, 'node-mavlink'));
const { MavLinkProtocolV2, common, minimal } = mav;
const REGISTRY = { ...minimal.REGISTRY, ...common.REGISTRY };

const { check, failures } = checker();

// Ports from the pid, so that parallel test runs do not collide.
const base = 20000 + (process.pid % 9000) * 4;
const ports = { sim: base, vehicle: base + 1, pilot: base + 2, gcs: base + 3 };

function bridgeConfig(dir) {
  const file = path.join(dir, 'bridge.yaml');
  writeFileSync(file, `scenario: ${scenario}
method: guarded
pilot:
  link: mavlink
  listen: 127.0.0.1:${ports.pilot}
  remote: 127.0.0.1:${ports.gcs}
  hold_button: 0
vehicle:
  link: mavlink
  listen: 127.0.0.1:${ports.vehicle}
  remote: 127.0.0.1:${ports.sim}
`);
  return file;
}

const start = (argv, logFile, program = cli) => spawnLogged(program, argv, logFile);

// The ground station: node-mavlink MANUAL_CONTROL at 20 Hz (system 255, component 190), x = +1000 (full forward),
// z = 500 (throttle centre); it also decodes what comes back to it (the bridge's heartbeats as a "vehicle").
function groundStation() {
  const socket = dgram.createSocket('udp4');
  socket.bind(ports.gcs, '127.0.0.1');
  const protocol = new MavLinkProtocolV2(255, 190);
  let seq = 0;
  let heartbeats = 0;
  socket.on('message', (buffer) => {
    const header = protocol.header(buffer);
    if (header.msgid === 0) heartbeats += 1;
  });
  const timer = setInterval(() => {
    const m = new common.ManualControl();
    Object.assign(m, { target: 1, x: 1000, y: 0, z: 500, r: 0, buttons: 0 });
    socket.send(protocol.serialize(m, seq++ % 256), ports.pilot, '127.0.0.1');
  }, 50);
  return { stop: () => { clearInterval(timer); socket.close(); }, heartbeats: () => heartbeats };
}


async function phaseChain() {
  const dir = path.join(out, 'chain');
  rmSync(dir, { recursive: true, force: true });
  mkdirSync(dir, { recursive: true });
  // What the bridge sends, decoded by node-mavlink: a tap socket in front of sim-vehicle would change the chain,
  // so the bridge's setpoints are checked in phase 1b below on the tap port.
  const sim = start(['sim-vehicle', scenario, '--mavlink', `127.0.0.1:${ports.sim}`, '--remote',
    `127.0.0.1:${ports.vehicle}`, '--duration', '5', '--out', path.join(dir, 'sim')], path.join(dir, 'sim.txt'));
  const bridge = start(['bridge', bridgeConfig(dir), '--duration', '6', '--out', path.join(dir, 'bridge')],
    path.join(dir, 'bridge.txt'));
  const gcs = groundStation();
  const simResult = await sim.done;
  bridge.child.kill('SIGINT');
  const bridgeResult = await bridge.done;
  gcs.stop();
  check(simResult.code === 0, `sim-vehicle exited 0 (${simResult.code})`);
  check(bridgeResult.code === 0, `bridge exited 0 (${bridgeResult.code})`);
  check(gcs.heartbeats() >= 3, `the ground station saw the bridge's heartbeats (${gcs.heartbeats()})`);

  const run = spawnSync(cli, ['run', scenario, '--duration', '5', '--no-timing', '--out', path.join(dir, 'run')],
    { encoding: 'utf8' });
  check(run.status === 0, 'safeteleop run exited 0');
  const chainSummary = JSON.parse(readFileSync(path.join(dir, 'sim', 'summary.json'), 'utf8'));
  const runSummary = JSON.parse(readFileSync(path.join(dir, 'run', 'summary.json'), 'utf8'));
  const chainLog = csv(path.join(dir, 'sim', 'log.csv'));
  const runLog = csv(path.join(dir, 'run', 'log.csv'));
  const chainEnd = chainLog[chainLog.length - 1];
  const runEnd = runLog[runLog.length - 1];
  const xc = Number(chainEnd.px);
  const xr = Number(runEnd.px);
  console.log(`chain: final x ${xc.toFixed(3)} m, min clearance ${chainSummary.min_clearance_m}; ` +
    `run: final x ${xr.toFixed(3)} m, min clearance ${runSummary.min_clearance_m}`);
  check(chainSummary.collided === false, 'no collision in the chain');
  check(Number(chainSummary.min_clearance_m) > 0, 'chain: clearance stays > 0');
  check(xc > 1.5, `chain: the pilot's full forward flew the vehicle towards the wall (x ${xc.toFixed(2)} > 1.5 m)`);
  check(xc < 3.0 - 0.3, 'chain: stopped before the wall (x + radius < 3.0 m)');
  check(Math.abs(xc - xr) < 0.15, `chain and run stop within 0.15 m of each other (${Math.abs(xc - xr).toFixed(3)})`);
  const bridgeLog = csv(path.join(dir, 'bridge', 'bridge_log.csv'));
  const assisting = bridgeLog.filter((r) => r.mode === 'assisting').length;
  const corrected = bridgeLog.filter((r) => r.status === 'correcting').length;
  check(assisting > 100, `bridge assisted for ${assisting} cycles`);
  check(corrected > 0, `the assistant corrected the pilot in ${corrected} cycles`);
}

async function phaseTap() {
  // The bridge's own datagrams, straight into node-mavlink: the tap plays the vehicle (it sends LOCAL_POSITION_NED
  // encoded by node-mavlink, the bridge answers with setpoints).
  const dir = path.join(out, 'tap');
  rmSync(dir, { recursive: true, force: true });
  mkdirSync(dir, { recursive: true });
  const tap = dgram.createSocket('udp4');
  tap.bind(ports.sim, '127.0.0.1');
  const protocol = new MavLinkProtocolV2(1, 1);
  const counts = { heartbeat: 0, setpoint: 0, badCrc: 0, unexpected: 0, accelOnly: 0 };
  let last = null;
  tap.on('message', (buffer) => {
    const header = protocol.header(buffer);
    const clazz = REGISTRY[header.msgid];
    const crcOk = clazz && mav.x25crc(buffer, 1, 2, clazz.MAGIC_NUMBER) === protocol.crc(buffer);
    if (!crcOk) { counts.badCrc += 1; return; }
    const data = protocol.data(protocol.payload(buffer), clazz);
    if (header.msgid === 0) counts.heartbeat += 1;
    else if (header.msgid === 84) {
      counts.setpoint += 1;
      if (data.typeMask === 0x0C3F && data.coordinateFrame === 1 && data.targetSystem === 1) counts.accelOnly += 1;
      last = data;
    } else counts.unexpected += 1;
  });
  const bridge = start(['bridge', bridgeConfig(dir), '--duration', '2'], path.join(dir, 'bridge.txt'));
  const gcs = groundStation();
  let seq = 0;
  const t0 = Date.now();
  const timer = setInterval(() => {
    const lp = new common.LocalPositionNed();
    Object.assign(lp, { timeBootMs: Date.now() - t0, x: 0, y: 0, z: -1, vx: 0, vy: 0, vz: 0 });
    tap.send(protocol.serialize(lp, seq++ % 256), ports.vehicle, '127.0.0.1');
  }, 20);
  await bridge.done;
  clearInterval(timer);
  gcs.stop();
  tap.close();
  console.log('tap:', JSON.stringify(counts), 'last setpoint', JSON.stringify(last));
  check(counts.badCrc === 0 && counts.unexpected === 0, 'node-mavlink decodes every datagram the bridge sent');
  check(counts.heartbeat >= 1, 'the bridge sends heartbeats');
  check(counts.setpoint > 30 && counts.accelOnly === counts.setpoint,
    `acceleration-only setpoints (type_mask 0x0C3F, LOCAL_NED, target 1): ${counts.accelOnly} of ${counts.setpoint}`);
  // Full forward = +x_W (east) = +y in NED, at the box's edge 2 m/s^2 (nothing is in reach at x = 0).
  check(last !== null && Math.abs(last.afy - 2.0) < 1e-6 && Math.abs(last.afx) < 1e-6,
    'full forward arrives as afy = +2 m/s^2 in NED');
}

async function phaseRestart() {
  const dir = path.join(out, 'restart');
  rmSync(dir, { recursive: true, force: true });
  mkdirSync(dir, { recursive: true });
  const bridge = start(['bridge', bridgeConfig(dir), '--duration', '6', '--out', path.join(dir, 'bridge')],
    path.join(dir, 'bridge.txt'));
  const gcs = groundStation();
  const simArgs = (name, seconds) => ['sim-vehicle', scenario, '--mavlink', `127.0.0.1:${ports.sim}`, '--remote',
    `127.0.0.1:${ports.vehicle}`, '--duration', String(seconds), '--out', path.join(dir, name)];
  const first = start(simArgs('sim1', 10), path.join(dir, 'sim1.txt'));
  await sleep(1500);
  first.child.kill('SIGKILL');  // the vehicle stops answering, mid-flight
  await first.done;
  await sleep(1000);
  const second = start(simArgs('sim2', 2), path.join(dir, 'sim2.txt'));
  const secondResult = await second.done;
  bridge.child.kill('SIGINT');
  const bridgeResult = await bridge.done;
  gcs.stop();
  check(secondResult.code === 0, 'the restarted sim-vehicle flew to its end');
  const text = bridgeResult.text;
  check(/vehicle state LOST/.test(text), 'the bridge reported the loss');
  check(/vehicle state back/.test(text), 'the bridge reported the recovery');
  const log = csv(path.join(dir, 'bridge', 'bridge_log.csv'));
  const firstStale = log.findIndex((r) => r.mode === 'state_stale');
  check(firstStale > 0, 'state_stale cycles after the kill');
  if (firstStale > 0) {
    const period = 1 / 30;
    const age = Number(log[firstStale].state_age);
    check(age <= 3 * period + 1e-9, `detected within 3 cycles: state age ${(1e3 * age).toFixed(1)} ms at detection`);
    const staleRows = log.filter((r) => r.mode === 'state_stale');
    check(staleRows.every((r) => Number(r.a_x) === 0 && Number(r.a_y) === 0 && Number(r.a_z) === 0),
      'no acceleration acted on stale state');
    const resumed = log.slice(firstStale).findIndex((r) => r.mode === 'assisting');
    check(resumed > 0, 'assisting again after the restart');
  }
  const sim2 = JSON.parse(readFileSync(path.join(dir, 'sim2', 'summary.json'), 'utf8'));
  check(sim2.collided === false && Number(sim2.min_clearance_m) > 0, 'the restarted flight stays clear');
}

mkdirSync(out, { recursive: true });
await phaseTap();
await phaseChain();
await phaseRestart();
console.log(failures() === 0 ? 'closed loop: all checks passed' : `closed loop: ${failures()} checks FAILED`);
process.exit(failures() === 0 ? 0 : 1);
