// `safeteleop serve --foxglove` against Foxglove's own client library (npm @foxglove/ws-protocol, over npm ws) —
// ctest serve.foxglove_view. A page flies the vehicle forward over /ws while a Foxglove client on /foxglove checks:
// serverInfo and the two advertised channels (jsonschema), subscribing to both, state frames at the flight's
// rate whose position follows the page's stick, scene updates (foxglove.SceneUpdate: the vehicle sphere at the
// state's position, the scenario's obstacles as triangle lists), a status answer to a write attempt (read-only),
// and that /foxglove without the subprotocol is refused.
//   node foxglove_view.mjs --deps NODE_MODULES --cli SAFETELEOP --scenario S.yaml
import { createRequire } from 'node:module';
import { spawn } from 'node:child_process';
import path from 'node:path';

const args = process.argv.slice(2);
const opt = (name) => args[args.indexOf(name) + 1];
const deps = path.resolve(opt('--deps'));
const requireDep = createRequire(path.join(deps, 'package.json'));
const WebSocket = requireDep(path.join(deps, 'ws'));
const { FoxgloveClient } = requireDep(path.join(deps, '@foxglove/ws-protocol'));

let failures = 0;
function check(ok, what) {
  console.log(`${ok ? 'ok  ' : 'FAIL'} ${what}`);
  if (!ok) failures += 1;
}
const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

const server = spawn(opt('--cli'), ['serve', opt('--scenario'), '--port', '0', '--foxglove'], { stdio: ['ignore', 'pipe', 'pipe'] });
let output = '';
server.stderr.on('data', (d) => { output += d; });
const port = await new Promise((resolve, reject) => {
  server.stdout.on('data', (d) => {
    output += d;
    const m = /serving http:\/\/127\.0\.0\.1:(\d+)\//.exec(output);
    if (m) resolve(Number(m[1]));
  });
  server.on('exit', () => reject(new Error('serve exited: ' + output)));
  setTimeout(() => reject(new Error('serve did not start: ' + output)), 20000);
});

// The pilot: a page on /ws holding the stick forward.
const page = new WebSocket(`ws://127.0.0.1:${port}/ws`, { origin: `http://127.0.0.1:${port}` });
await new Promise((r) => page.on('open', r));
let seq = 0;
const stick = setInterval(() => page.send(JSON.stringify({ type: 'input', h: [1, 0, 0], seq: ++seq, source: 'keyboard', stop: false })), 50);

// The viewer.
const ws = new WebSocket(`ws://127.0.0.1:${port}/foxglove`, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]);
const client = new FoxgloveClient({ ws });
let info = null;
let channels = [];
const subs = new Map();
const received = { state: [], scene: [] };
const statuses = [];
client.on('serverInfo', (i) => { info = i; });
client.on('status', (s) => statuses.push(s));
client.on('advertise', (cs) => {
  channels = cs;
  for (const c of cs) subs.set(client.subscribe(c.id), c);
});
const decoder = new TextDecoder();
client.on('message', ({ subscriptionId, timestamp, data }) => {
  const channel = subs.get(subscriptionId);
  const json = JSON.parse(decoder.decode(new Uint8Array(data.buffer, data.byteOffset, data.byteLength)));
  if (channel.topic === '/safeteleop/state') received.state.push({ timestamp, json });
  if (channel.topic === '/safeteleop/scene') received.scene.push({ timestamp, json });
});
await sleep(3000);

check(/ws:\/\/127\.0\.0\.1:\d+\/foxglove/.test(output), 'serve names the Foxglove address');
check(info !== null && info.name === 'safeteleop serve', 'serverInfo');
check(ws.protocol === 'foxglove.websocket.v1', `subprotocol negotiated (${ws.protocol})`);
const topics = channels.map((c) => c.topic).sort();
check(JSON.stringify(topics) === JSON.stringify(['/safeteleop/scene', '/safeteleop/state']), `channels ${topics}`);
check(channels.every((c) => c.encoding === 'json' && c.schemaEncoding === 'jsonschema' && JSON.parse(c.schema)), 'jsonschema schemas');
check(channels.some((c) => c.schemaName === 'foxglove.SceneUpdate'), 'the scene is a foxglove.SceneUpdate');
console.log(`received: ${received.state.length} state, ${received.scene.length} scene messages in 3 s`);
check(received.state.length >= 45 && received.scene.length >= 45, 'both channels stream at the flight rate (>= 15 Hz)');
let increasing = true;
for (let i = 1; i < received.state.length; ++i) if (received.state[i].timestamp < received.state[i - 1].timestamp) increasing = false;
check(increasing, 'timestamps increase');
const first = received.state[0]?.json;
const last = received.state[received.state.length - 1]?.json;
check(first?.type === 'state' && last.p[0] > first.p[0] + 0.2, `the state follows the page's stick (x ${first?.p[0].toFixed(2)} -> ${last?.p[0].toFixed(2)})`);
const scene = received.scene[received.scene.length - 1]?.json;
const vehicle = scene?.entities.find((e) => e.id === 'vehicle');
const sets = ['plan', 'halfspaces', 'reach', 'tube'];
const obstacles = scene?.entities.filter((e) => e.id !== 'vehicle' && !sets.includes(e.id)) ?? [];
check(vehicle && vehicle.spheres.length === 1 && vehicle.frame_id === 'world', 'the scene has the vehicle sphere');
check(obstacles.length === 3 && obstacles.every((o) => o.triangles[0].points.length >= 36), 'and the three walls as closed hulls');
check(received.scene.every((m) => sets.every((id) => m.json.entities.some((e) => e.id === id))), 'every update has the set entities');
const withPlan = received.scene.filter((m) => m.json.entities.find((e) => e.id === 'plan').lines.length === 1).length;
const withReach = received.scene.filter((m) => m.json.entities.find((e) => e.id === 'reach').spheres.length > 0).length;
console.log(`live scene: ${withPlan} updates with a plan, ${withReach} with reach sets`);
check(withPlan > 0 && withReach > 0, 'the assistant\'s plan and reach sets appear in the live scene');
const nearest = received.state.reduce((best, s) => (Math.abs(Number(s.timestamp - received.scene[received.scene.length - 1].timestamp)) <
  Math.abs(Number(best.timestamp - received.scene[received.scene.length - 1].timestamp)) ? s : best));
check(Math.abs(vehicle.spheres[0].pose.position.x - nearest.json.p[0]) < 1e-9, 'the sphere is at the state\'s position');

// Read-only: anything but subscribe / unsubscribe is answered with a status, and the flight goes on.
ws.send(JSON.stringify({ op: 'advertise', channels: [{ id: 1, topic: '/cmd', encoding: 'json', schemaName: 'x' }] }));
await sleep(300);
check(statuses.some((s) => s.level === 2 && /read-only/.test(s.message)), 'a write attempt gets an error status');
// Unsubscribe: the messages stop.
for (const id of subs.keys()) client.unsubscribe(id);
await sleep(200);
const count = received.state.length + received.scene.length;
await sleep(500);
check(received.state.length + received.scene.length === count, 'unsubscribed: no more messages');

// Without the subprotocol: refused.
const plain = new WebSocket(`ws://127.0.0.1:${port}/foxglove`);
const refused = await new Promise((resolve) => {
  plain.on('unexpected-response', (req, res) => resolve(res.statusCode));
  plain.on('open', () => resolve('open'));
  plain.on('error', () => resolve('error'));
});
check(refused === 400, `/foxglove without the subprotocol: ${refused}`);

clearInterval(stick);
page.close();
client.close();
server.kill('SIGINT');
await new Promise((r) => server.on('exit', r));
console.log(failures === 0 ? 'foxglove view: all checks passed' : `foxglove view: ${failures} checks FAILED`);
process.exit(failures === 0 ? 0 : 1);
