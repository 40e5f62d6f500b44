// Shared by the bridge's closed-loop scripts (closed_loop.mjs over MAVLink, dds_closed_loop.mjs over DDS): the
// ok / FAIL checker, child processes whose output is kept (and written to a log file when they exit), CSV logs.
import { spawn } from 'node:child_process';
import { readFileSync, writeFileSync } from 'node:fs';

export function checker() {
  let failures = 0;
  return {
    check(ok, what) {
      console.log(`${ok ? 'ok  ' : 'FAIL'} ${what}`);
      if (!ok) failures += 1;
    },
    failures: () => failures,
  };
}

export const sleep = (ms) => new Promise((r) => setTimeout(r, ms));

/// `program argv`, stdout and stderr kept; `done` resolves to { code, signal, text } when it exits.
export function spawnLogged(program, argv, logFile) {
  const child = spawn(program, argv, { stdio: ['ignore', 'pipe', 'pipe'] });
  let text = '';
  child.stdout.on('data', (d) => { text += d; });
  child.stderr.on('data', (d) => { text += d; });
  const done = new Promise((resolve) => child.on('exit', (code, signal) => {
    writeFileSync(logFile, text);
    resolve({ code, signal, text });
  }));
  return { child, done, output: () => text };
}

/// Rows of a CSV file with a header line, as objects of strings.
export function csv(file) {
  const lines = readFileSync(file, 'utf8').trim().split('\n');
  const names = lines[0].split(',');
  return lines.slice(1).map((l) => Object.fromEntries(l.split(',').map((v, i) => [names[i], v])));
}
