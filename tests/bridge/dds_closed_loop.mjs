// The whole chain over DDS (ctest bridge.dds_closed_loop): `safeteleop sim-vehicle --ros2 | --px4-dds` +
// `safeteleop bridge` + a scripted pilot that is safeteleop_dds_peer (eProsima Fast DDS, an independent DDS with
// its own types) publishing sensor_msgs/Joy full forward into a wall. Loopback-only DDS, a domain id from the pid.
//   ros2:  Odometry (heading 30°, twist in the body frame) in, AccelStamped out; the vehicle stops before the
//          wall as `safeteleop run` does; the peer decodes the status topic (DiagnosticArray) and sees corrections;
//   px4:   VehicleOdometry (heading 30°, velocity in BODY_FRD) in, OffboardControlMode + TrajectorySetpoint out,
//          offboard and arm requested; the peer decodes the setpoints: acceleration only (NaN elsewhere); then
//          the pilot stops (pilot_lost: braking through the assistant) and the vehicle is killed (state_stale
//          within 3 cycles, zero-velocity setpoints decoded by the peer);
//   cloud: no map: the wall only as a simulated depth sensor's PointCloud2; the vehicle stops before it.
// Discovery to the first acceleration setpoint is measured from the bridge's start (target <= 2 s).
//   node dds_closed_loop.mjs --cli SAFETELEOP --peer DDS_PEER --scenario WALL.yaml --out DIR
import { spawnSync } from 'node:child_process';
import { mkdirSync, readFileSync, rmSync, writeFileSync } from 'node:fs';
import path from 'node:path';
import { checker, csv, sleep, spawnLogged } from './chain.mjs';

const args = process.argv.slice(2);
const opt = (name) => args[args.indexOf(name) + 1];
const cli = opt('--cli');
const peer = opt('--peer');
const scenario = path.resolve(opt('--scenario'));
const out = path.resolve(opt('--out'));
const domain = 10 + (process.pid % 130);  // the gtests use 150..229

const { check, failures } = checker();

const start = (argv, logFile, program = cli) => spawnLogged(program, argv, logFile);
const peerArgs = (qos, ...rest) => ['--domain', String(domain), '--qos', qos, ...rest];
function jsonLines(text) {
  return text.split('\n').filter((l) => l.startsWith('{')).map((l) => JSON.parse(l));
}

function bridgeConfig(dir, vehicle, extra = '') {
  const file = path.join(dir, 'bridge.yaml');
  writeFileSync(file, `scenario: ${scenario}
method: guarded
dds: { domain: ${domain}, loopback_only: true }
pilot: { link: ros2, input: joy, topic: /joy, axes: { forward: 3, left: 2, up: 1 } }
vehicle: ${vehicle}
status: { topic: safeteleop/status }
${extra}`);
  return file;
}

let runEnd = null;
function runReference(dir) {
  if (runEnd) return runEnd;
  const run = spawnSync(cli, ['run', scenario, '--method', 'guarded', '--duration', '5', '--no-timing', '--out',
    path.join(dir, 'run')], { encoding: 'utf8' });
  check(run.status === 0, 'safeteleop run exited 0');
  const log = csv(path.join(dir, 'run', 'log.csv'));
  runEnd = Number(log[log.length - 1].px);
  return runEnd;
}

function firstSetpoint(bridgeLog) {
  const row = bridgeLog.find((r) => r.mode === 'assisting');
  return row ? Number(row.t) : Infinity;
}

async function flight(name, simArgs, vehicle, { extra = '', cloud = false, tolerance = 0.15 } = {}) {
  const dir = path.join(out, name);
  rmSync(dir, { recursive: true, force: true });
  mkdirSync(dir, { recursive: true });
  const sim = start(['sim-vehicle', scenario, ...simArgs, '--loopback', '--domain', String(domain), '--duration',
    '5', '--out', path.join(dir, 'sim')], path.join(dir, 'sim.txt'));
  await sleep(300);
  const bridge = start(['bridge', bridgeConfig(dir, vehicle, extra), '--duration', '6.5', '--out',
    path.join(dir, 'bridge')], path.join(dir, 'bridge.txt'));
  // Mode-2 right stick full forward (axis 3 = +1), the left stick centred.
  const pilot = start(peerArgs('reliable', 'joy', 'rt/joy', '--rate', '30', '--duration', '6', '--axes',
    '0,0,0,1,0,0'), path.join(dir, 'pilot.txt'), peer);
  const status = start(peerArgs('reliable', 'echo', 'DiagnosticArray', 'rt/safeteleop/status', '--count', '120',
    '--timeout', '8'), path.join(dir, 'status.txt'), peer);
  const simResult = await sim.done;
  const bridgeResult = await bridge.done;
  pilot.child.kill('SIGINT');
  await pilot.done;
  const statusResult = await status.done;
  check(simResult.code === 0, `${name}: sim-vehicle exited 0 (${simResult.code})`);
  check(bridgeResult.code === 0, `${name}: bridge exited 0 (${bridgeResult.code})`);

  const xr = runReference(out);
  const summary = JSON.parse(readFileSync(path.join(dir, 'sim', 'summary.json'), 'utf8'));
  const log = csv(path.join(dir, 'sim', 'log.csv'));
  const xc = Number(log[log.length - 1].px);
  console.log(`${name}: final x ${xc.toFixed(3)} m (run ${xr.toFixed(3)} m), min clearance ${summary.min_clearance_m}`);
  check(summary.collided === false && Number(summary.min_clearance_m) > 0, `${name}: no collision, clearance > 0`);
  check(xc > 1.5, `${name}: the pilot's full forward flew the vehicle towards the wall (x ${xc.toFixed(2)} > 1.5)`);
  check(xc < 3.0 - 0.3, `${name}: stopped before the wall (x + radius < 3.0 m)`);
  check(Math.abs(xc - xr) < tolerance || (cloud && xc <= xr + 0.05 && xc > xr - tolerance),
    `${name}: stops within ${tolerance} m of run (${(xc - xr).toFixed(3)})`);
  const bridgeLog = csv(path.join(dir, 'bridge', 'bridge_log.csv'));
  const corrected = bridgeLog.filter((r) => r.status === 'correcting').length;
  check(corrected > 0, `${name}: the assistant corrected the pilot in ${corrected} cycles`);
  const first = firstSetpoint(bridgeLog);
  console.log(`${name}: discovery to the first assisted setpoint ${first.toFixed(3)} s after the bridge started`);
  check(first <= 2.0, `${name}: first assisted setpoint within 2 s of start (${first.toFixed(3)} s)`);
  const statuses = jsonLines(statusResult.text);
  const values = (m) => Object.fromEntries(m.status[0].values.map((kv) => [kv.key, kv.value]));
  const corrections = statuses.filter((m) => m.status.length === 1 && values(m).status === 'correcting');
  check(statuses.length >= 60, `${name}: Fast DDS decoded ${statuses.length} status messages`);
  check(corrections.length > 0 && corrections.every((m) => m.status[0].level === 1 &&
    Number(values(m).clearance) > 0 && Number.isFinite(Number(values(m).a_corrective_x))),
  `${name}: ${corrections.length} of them report corrections (level WARN, clearance, a_corrective)`);
  return { dir, bridgeText: bridgeResult.text, simText: simResult.text };
}

async function px4Faults() {
  // The pilot stops after 1.5 s (pilot_lost: braking through the assistant), the vehicle is killed at 2.5 s
  // (state_stale: zero-velocity setpoints, never the assistant on old state). The peer reads the setpoints.
  const dir = path.join(out, 'px4_faults');
  rmSync(dir, { recursive: true, force: true });
  mkdirSync(dir, { recursive: true });
  const sim = start(['sim-vehicle', scenario, '--px4-dds', '--loopback', '--domain', String(domain), '--duration',
    '10'], path.join(dir, 'sim.txt'));
  await sleep(300);
  const setpoints = start(peerArgs('px4', 'echo', 'TrajectorySetpoint', 'rt/fmu/in/trajectory_setpoint', '--count',
    '100000', '--timeout', '5'), path.join(dir, 'setpoints.txt'), peer);
  const bridge = start(['bridge', bridgeConfig(dir, '{ link: px4_dds }'), '--duration', '4.5', '--out',
    path.join(dir, 'bridge')], path.join(dir, 'bridge.txt'));
  const pilot = start(peerArgs('reliable', 'joy', 'rt/joy', '--rate', '30', '--duration', '1.5', '--axes',
    '0,0,0,0.5,0,0'), path.join(dir, 'pilot.txt'), peer);
  await sleep(2500);
  sim.child.kill('SIGKILL');
  await sim.done;
  await bridge.done;
  await pilot.done;
  const sp = jsonLines((await setpoints.done).text);
  const log = csv(path.join(dir, 'bridge', 'bridge_log.csv'));
  const lost = log.findIndex((r) => r.mode === 'pilot_lost' && Number(r.t) > 1.0);
  check(lost > 0, `px4 faults: the pilot's silence is pilot_lost (from t ${lost > 0 ? log[lost].t : '-'} s)`);
  const lastFresh = log.reduce((k, r, i) => (Number(r.state_age) < 0.034 ? i : k), -1);
  const stale = log.findIndex((r, i) => i > lastFresh && r.mode === 'state_stale');
  check(stale > 0 && stale - lastFresh <= 3,
    `px4 faults: the killed vehicle is state_stale within 3 cycles (${stale - lastFresh})`);
  const braking = sp.filter((m) => m.velocity.every((v) => v === 0) && m.acceleration.every((a) => a === 'nan') &&
    m.position.every((p) => p === 'nan'));
  const accelOnly = sp.filter((m) => m.acceleration.every((a) => typeof a === 'number') &&
    m.velocity.every((v) => v === 'nan') && m.position.every((p) => p === 'nan') && m.yaw === 'nan');
  console.log(`px4 faults: the peer decoded ${sp.length} setpoints: ${accelOnly.length} acceleration-only, ` +
    `${braking.length} zero-velocity`);
  check(accelOnly.length > 30, 'px4 faults: acceleration-only setpoints while the state is fresh');
  check(braking.length > 10 && braking.length + accelOnly.length === sp.length,
    'px4 faults: zero-velocity setpoints once the state is stale, nothing else');
}

mkdirSync(out, { recursive: true });
await flight('ros2', ['--ros2', '--yaw', '30'], '{ link: ros2 }');
const px4 = await flight('px4', ['--px4-dds', '--yaw', '30', '--body-velocity'],
  '{ link: px4_dds, offboard: true, arm: true, command_delay: 0.5 }');
check(/commands 2/.test(px4.simText), 'px4: sim-vehicle received the offboard and arm requests');
await flight('cloud', ['--ros2', '--point-cloud'], '{ link: ros2 }',
  { extra: 'map: none\nobstacles: { link: ros2, topic: points }\n', cloud: true, tolerance: 0.3 });
await px4Faults();
console.log(failures() === 0 ? 'dds closed loop: all checks passed' : `dds closed loop: ${failures()} checks FAILED`);
process.exit(failures() === 0 ? 0 : 1);
