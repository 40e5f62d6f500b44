// The independent side of the MAVLink tests (tests/bridge/test_mavlink_interop.cpp): node-mavlink (npm, not our
// code) encodes and decodes MAVLink v2 frames.
//   node mavlink_peer.mjs --deps NODE_MODULES encode          prints the frames of a fixed list, one hex line each
//   node mavlink_peer.mjs --deps NODE_MODULES decode < FILE   one hex frame per input line -> one JSON line each:
//       {"name", "msgid", "seq", "sysid", "compid", "crc_ok", "fields": {...}} (NaN as the string "NaN")
import { createRequire } from 'node:module';
import { readFileSync } from 'node:fs';
import path from 'node:path';

const args = process.argv.slice(2);
const deps = path.resolve(args[args.indexOf('--deps') + 1]);
const mode = args[args.length - 1];
const require = createRequire(path.join(deps, 'node-mavlink', 'package.json'));
const mav = require(path.join(deps, 'node-mavlink'));
const { MavLinkProtocolV2, minimal, common } = mav;
const REGISTRY = { ...minimal.REGISTRY, ...common.REGISTRY };

function fixedMessages() {
  const list = [];
  const hb = new minimal.Heartbeat();
  Object.assign(hb, { customMode: 0x00060000, type: 2, autopilot: 12, baseMode: 129, systemStatus: 4, mavlinkVersion: 3 });
  list.push(hb);
  const mc = new common.ManualControl();
  Object.assign(mc, { target: 1, x: 1000, y: -250, z: 500, r: 0, buttons: 5 });
  list.push(mc);
  const mc2 = new common.ManualControl();
  Object.assign(mc2, { target: 0, x: -1000, y: 0, z: 0, r: 0, buttons: 0 });
  list.push(mc2);
  const lp = new common.LocalPositionNed();
  Object.assign(lp, { timeBootMs: 123456, x: 1.5, y: -2.25, z: -1.0, vx: 0.5, vy: 0, vz: 0 });
  list.push(lp);
  const od = new common.Odometry();
  const pose = new Array(21).fill(0); pose[0] = NaN; pose[20] = 0.125;
  const vel = new Array(21).fill(0); vel[0] = 0.01;
  Object.assign(od, { timeUsec: 1234567890123n, x: 1, y: 2, z: -3, q: [1, 0, 0, 0], vx: 0.25, vy: -0.5, vz: 0,
    rollspeed: 0, pitchspeed: 0, yawspeed: 0.5, poseCovariance: pose, velocityCovariance: vel, frameId: 1, childFrameId: 12,
    resetCounter: 3, estimatorType: 0, quality: 100 });
  list.push(od);
  const sp = new common.SetPositionTargetLocalNed();
  Object.assign(sp, { timeBootMs: 5000, x: 0, y: 0, z: 0, vx: 0, vy: 0, vz: 0, afx: 0.75, afy: -0.5, afz: 1.25, yaw: 0,
    yawRate: 0, typeMask: 0x0C3F, targetSystem: 1, targetComponent: 1, coordinateFrame: 1 });
  list.push(sp);
  const cl = new common.CommandLong();
  Object.assign(cl, { _param1: 1, _param2: 0, _param3: 0, _param4: 0, _param5: 0, _param6: 0, _param7: 0, command: 400,
    targetSystem: 1, targetComponent: 1, confirmation: 0 });
  list.push(cl);
  const ack = new common.CommandAck();
  Object.assign(ack, { command: 400, result: 0 });
  list.push(ack);
  return list;
}

function plain(value) {
  if (typeof value === 'bigint') return value.toString();
  if (typeof value === 'number' && Number.isNaN(value)) return 'NaN';
  if (Array.isArray(value)) return value.map(plain);
  return value;
}

if (mode === 'encode') {
  const protocol = new MavLinkProtocolV2(42, 17);
  fixedMessages().forEach((m, seq) => process.stdout.write(protocol.serialize(m, seq).toString('hex') + '\n'));
} else if (mode === 'decode') {
  const lines = readFileSync(0, 'utf8').split('\n').filter((l) => l.length > 0);
  for (const line of lines) {
    const buffer = Buffer.from(line, 'hex');
    const protocol = new MavLinkProtocolV2();
    const header = protocol.header(buffer);
    const clazz = REGISTRY[header.msgid];
    const crcOk = clazz !== undefined &&
      mav.x25crc(buffer, 1, 2, clazz.MAGIC_NUMBER) === protocol.crc(buffer) &&
      buffer.length === 10 + header.payloadLength + 2;
    const out = { name: clazz ? clazz.MSG_NAME : null, msgid: header.msgid, seq: header.seq, sysid: header.sysid,
      compid: header.compid, crc_ok: crcOk, fields: {} };
    if (clazz) {
      const data = protocol.data(protocol.payload(buffer), clazz);
      for (const f of clazz.FIELDS) out.fields[f.name] = plain(data[f.name]);
    }
    process.stdout.write(JSON.stringify(out) + '\n');
  }
} else {
  process.stderr.write('usage: mavlink_peer.mjs --deps NODE_MODULES encode|decode\n');
  process.exit(2);
}
