// flight.mcap read by an independent MCAP implementation (npm @mcap/core, Foxglove's reference reader; zstd by
// fzstd; CDR by @foxglove/rosmsg2-serialization with the file's own ros2msg schemas) — ctest report.mcap_reader.
//   node mcap_check.mjs --deps NODE_MODULES --cli SAFETELEOP --scenario S.yaml --out DIR
//   node mcap_check.mjs --deps NODE_MODULES --file F.mcap --expect N --compression zstd|''   (structure only)
// Flies the scenario with `safeteleop run --mcap`, then checks: the streaming reader with CRC validation reads every
// record (data-section CRC, chunk CRCs, summary CRC) and the indexed reader the summary (statistics, chunk indexes,
// message indexes); both give the same messages, in log-time order, per channel one per log.csv row; every JSON
// message parses and equals log.csv; every CDR message decodes with its ros2msg schema to log.csv's numbers.
import { createRequire } from 'node:module';
import { spawnSync } from 'node:child_process';
import { readFileSync, mkdirSync } from 'node:fs';
import path from 'node:path';

const args = process.argv.slice(2);
const opt = (name) => args[args.indexOf(name) + 1];
const deps = path.resolve(opt('--deps'));
const out = path.resolve(opt('--out'));
const requireDep = createRequire(path.join(deps, 'package.json'));
const { McapIndexedReader, McapStreamReader } = await import(path.join(deps, '@mcap/core/dist/esm/index.js'));
const { decompress } = requireDep(path.join(deps, 'fzstd'));
const { parse: parseMessageDefinition } = requireDep(path.join(deps, '@foxglove/rosmsg'));
const { MessageReader } = requireDep(path.join(deps, '@foxglove/rosmsg2-serialization'));

let failures = 0;
function check(ok, what) {
  console.log(`${ok ? 'ok  ' : 'FAIL'} ${what}`);
  if (!ok) failures += 1;
}

// --file F --expect N --compression C: only the structure of any MCAP file (tests/report/test_mcap.cpp).
const only = args.includes('--file');
let file;
let rows = [];
if (only) {
  file = readFileSync(path.resolve(opt('--file')));
} else {
  mkdirSync(out, { recursive: true });
  const run = spawnSync(opt('--cli'), ['run', opt('--scenario'), '--mcap', '--no-timing', '--out', out], { encoding: 'utf8' });
  check(run.status === 0, `safeteleop run --mcap exited 0 (${run.status}) ${run.stderr.slice(0, 200)}`);
  file = readFileSync(path.join(out, 'flight.mcap'));
  const lines = readFileSync(path.join(out, 'log.csv'), 'utf8').trim().split('\n');
  const names = lines[0].split(',');
  rows = lines.slice(1).map((l) => Object.fromEntries(l.split(',').map((v, i) => [names[i], v])));
}
const decompressHandlers = { zstd: (data, size) => decompress(data, new Uint8Array(Number(size))) };

// 1. streaming, CRCs validated
const stream = new McapStreamReader({ decompressHandlers, validateCrcs: true });
stream.append(file);
const types = {};
const streamed = [];
let record;
let streamError = null;
try {
  while ((record = stream.nextRecord()) !== undefined) {
    types[record.type] = (types[record.type] ?? 0) + 1;
    if (record.type === 'Message') streamed.push(record);
  }
} catch (e) {
  streamError = e;
}
check(streamError === null, `the streaming reader (CRC validation on) reads every record ${streamError ?? ''}`);
check(stream.done(), 'the stream ends with the footer and magic');
console.log('records:', JSON.stringify(types));
check(types.Header === 1 && types.Footer === 1 && types.DataEnd === 1, 'header, data end and footer once');

// 2. indexed
const readable = {
  size: async () => BigInt(file.length),
  read: async (offset, length) => file.subarray(Number(offset), Number(offset + length)),
};
const reader = await McapIndexedReader.Initialize({ readable, decompressHandlers });
const stats = reader.statistics;
check(stats !== undefined, 'the summary has statistics');
check(Number(stats.messageCount) === streamed.length, `statistics.messageCount ${stats.messageCount} = streamed ${streamed.length}`);
check(reader.chunkIndexes.length >= 1 && reader.chunkIndexes.length === stats.chunkCount, `chunk indexes ${reader.chunkIndexes.length}`);
const compression = only ? opt('--compression') : 'zstd';
check(reader.chunkIndexes.every((c) => c.compression === compression && c.messageIndexOffsets.size > 0),
  `'${compression}' chunks with message indexes`);
check(reader.header.library === 'safeteleop', 'header.library');
if (only) {
  const indexedOnly = [];
  for await (const m of reader.readMessages()) indexedOnly.push(m);
  const expect = Number(opt('--expect'));
  check(indexedOnly.length === expect && streamed.length === expect, `${expect} messages, streamed and indexed`);
  const text = new TextDecoder();
  check(indexedOnly.every((m) => text.decode(m.data) === `m${m.channelId}-${m.sequence}`), 'payloads intact');
  check(indexedOnly.every((m, i) => i === 0 || m.logTime >= indexedOnly[i - 1].logTime), 'log-time order across chunks');
  console.log(failures === 0 ? 'mcap: all checks passed' : `mcap: ${failures} checks FAILED`);
  process.exit(failures === 0 ? 0 : 1);
}
const topics = new Map([...reader.channelsById.values()].map((c) => [c.topic, c]));
const expectTopics = ['/safeteleop/state', '/safeteleop/command', '/safeteleop/status', '/safeteleop/scene',
  '/safeteleop/odometry', '/safeteleop/accel_assisted', '/safeteleop/accel_operator'];
check(expectTopics.every((t) => topics.has(t)), 'every channel is in the summary');
const indexed = [];
for await (const m of reader.readMessages()) indexed.push(m);
check(indexed.length === streamed.length, `indexed readMessages ${indexed.length} = streamed`);
let ordered = true;
for (let i = 1; i < indexed.length; ++i) if (indexed[i].logTime < indexed[i - 1].logTime) ordered = false;
check(ordered, 'readMessages yields log-time order');
for (const [id, count] of stats.channelMessageCounts) {
  check(Number(count) === rows.length, `${reader.channelsById.get(id).topic}: ${count} messages = ${rows.length} log rows`);
}

// 3. contents
const byTopic = (topic) => indexed.filter((m) => m.channelId === topics.get(topic).id);
const close = (a, b) => Math.abs(Number(a) - Number(b)) <= 1e-9 * Math.max(1, Math.abs(Number(b)));
const text = new TextDecoder();
const state = byTopic('/safeteleop/state').map((m) => JSON.parse(text.decode(m.data)));
check(state.every((s, i) => close(s.position.x, rows[i].px) && close(s.velocity.z, rows[i].vz) && close(s.t, rows[i].t)),
  'state messages equal log.csv');
const status = byTopic('/safeteleop/status').map((m) => JSON.parse(text.decode(m.data)));
check(status.every((s, i) => s.status === rows[i].status), 'status messages equal log.csv');
const scene = byTopic('/safeteleop/scene').map((m) => JSON.parse(text.decode(m.data)));
check(scene.every((s) => s.entities.length >= 1 && s.entities[0].spheres.length === 1 &&
  s.entities.filter((e) => !['vehicle', 'plan', 'halfspaces', 'reach', 'tube'].includes(e.id)).length === 3 &&
  s.entities.filter((e) => !['vehicle', 'plan', 'halfspaces', 'reach', 'tube'].includes(e.id))
    .every((e) => e.triangles[0].points.length % 3 === 0 && e.triangles[0].points.length >= 12)),
  'scene updates: the vehicle sphere and each obstacle as a closed triangle list');
const entity = (s, id) => s.entities.find((e) => e.id === id);
check(scene.every((s) => entity(s, 'plan') && entity(s, 'halfspaces') && entity(s, 'reach') && entity(s, 'tube')),
  'every scene update carries the plan, half-space, reach and tube entities');
if (args.includes('--tube-scenario')) {
  // A scenario with a disturbance set: its tube method has mRPI sets, drawn at k = N/4, N/2, 3N/4, N.
  const tubeOut = path.join(out, 'tube');
  const tubeRun = spawnSync(opt('--cli'), ['run', opt('--tube-scenario'), '--method', 'tube', '--duration', '2', '--mcap',
    '--no-timing', '--out', tubeOut], { encoding: 'utf8' });
  check(tubeRun.status === 0, 'the tube scenario flew');
  const tubeFile = readFileSync(path.join(tubeOut, 'flight.mcap'));
  const tubeReader = await McapIndexedReader.Initialize({
    readable: { size: async () => BigInt(tubeFile.length), read: async (o, l) => tubeFile.subarray(Number(o), Number(o + l)) },
    decompressHandlers });
  const sceneChannel = [...tubeReader.channelsById.values()].find((c) => c.topic === '/safeteleop/scene');
  let tubes = 0;
  for await (const m of tubeReader.readMessages({ topics: ['/safeteleop/scene'] })) {
    const e = JSON.parse(text.decode(m.data)).entities.find((x) => x.id === 'tube');
    if (m.channelId === sceneChannel.id && e.spheres.length === 4 && e.spheres.every((x) => x.size.x > 0)) tubes += 1;
  }
  check(tubes > 0, `tube sets (k = N/4 ... N) drawn in ${tubes} scene updates of the tube method`);
}
const withPlan = scene.filter((s) => entity(s, 'plan')?.lines.length === 1);
const withPlanes = scene.filter((s) => entity(s, 'halfspaces')?.triangles.length === 1);
console.log(`scene: ${withPlan.length} cycles with a plan, ${withPlanes.length} with half-spaces`);
check(withPlan.length > 0 && withPlanes.length > 0, 'the assistant\'s plan and planes appear while it acts near the wall');
check(scene.every((s) => (entity(s, 'reach')?.spheres ?? []).every((e) => ['x', 'y', 'z'].every((a) => e.size[a] >= 0) &&
  Math.abs(Math.hypot(e.pose.orientation.x, e.pose.orientation.y, e.pose.orientation.z, e.pose.orientation.w) - 1) < 1e-9)),
  'reach ellipsoids: non-negative axes, unit quaternions');
check(scene.some((s) => entity(s, 'reach')?.spheres.length === 4), 'reach ellipsoids at k = N/4, N/2, 3N/4, N');
for (const [topic, field] of [['/safeteleop/accel_assisted', 'a'], ['/safeteleop/accel_operator', 'ah']]) {
  const channel = topics.get(topic);
  const schema = reader.schemasById.get(channel.schemaId);
  check(schema.encoding === 'ros2msg' && channel.messageEncoding === 'cdr', `${topic}: ros2msg / cdr`);
  const definitions = parseMessageDefinition(text.decode(schema.data), { ros2: true });
  const cdr = new MessageReader(definitions);
  const decoded = byTopic(topic).map((m) => cdr.readMessage(m.data));
  check(decoded.every((d, i) => close(d.accel.linear.x, rows[i][field + 'x']) && close(d.accel.linear.y, rows[i][field + 'y']) &&
    d.header.frame_id === 'world' && Math.abs(d.header.stamp.sec + d.header.stamp.nanosec * 1e-9 - Number(rows[i].t)) < 1e-8),
    `${topic}: CDR decodes to log.csv's command and time`);
}
{
  const channel = topics.get('/safeteleop/odometry');
  const definitions = parseMessageDefinition(text.decode(reader.schemasById.get(channel.schemaId).data), { ros2: true });
  const cdr = new MessageReader(definitions);
  const decoded = byTopic('/safeteleop/odometry').map((m) => cdr.readMessage(m.data));
  check(decoded.every((d, i) => close(d.pose.pose.position.y, rows[i].py) && close(d.twist.twist.linear.x, rows[i].vx) &&
    d.child_frame_id === 'base_link' && d.pose.pose.orientation.w === 1 && d.pose.covariance.length === 36),
    '/safeteleop/odometry: CDR decodes to log.csv\'s state');
}
if (args.includes('--compare')) {
  // `compare --mcap`: one flight.mcap per run, each complete (CRCs) with 7 messages per log row.
  const compareOut = path.join(out, 'compare');
  const cmp = spawnSync(opt('--cli'), ['compare', opt('--scenario'), '--methods', 'none,guarded', '--duration', '2',
    '--mcap', '--no-timing', '--out', compareOut], { encoding: 'utf8' });
  check(cmp.status === 0, 'compare --mcap exited 0');
  for (const run of ['none-s1', 'guarded-s1']) {
    const f = readFileSync(path.join(compareOut, run, 'flight.mcap'));
    const n = readFileSync(path.join(compareOut, run, 'log.csv'), 'utf8').trim().split('\n').length - 1;
    const r = new McapStreamReader({ decompressHandlers, validateCrcs: true });
    r.append(f);
    let messages = 0;
    let rec;
    let error = null;
    try {
      while ((rec = r.nextRecord()) !== undefined) if (rec.type === 'Message') messages += 1;
    } catch (e) { error = e; }
    check(error === null && r.done() && messages === 7 * n, `compare ${run}: ${messages} messages = 7 x ${n} rows, CRCs valid`);
  }
}
console.log(failures === 0 ? 'mcap: all checks passed' : `mcap: ${failures} checks FAILED`);
process.exit(failures === 0 ? 0 : 1);
