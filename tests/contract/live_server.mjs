// A semnav-server child process for the node tests: its defaults, a free port, a fresh database.
import { spawn } from 'node:child_process';
import { mkdtempSync, rmSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join } from 'node:path';

export const kStartupTimeoutMs = 60_000;  // a loaded 2-core build machine
// Wall-clock safety net of the waits in sim time: this long without any sim time passing is a hung
// server (a loaded 2-core machine runs the simulation at 0.06-0.2x real time, never at 0).
export const kHangMs = 120_000;

const Sleep = ms => new Promise(r => setTimeout(r, ms));

// "--key value" pairs of argv as an object.
export function ParseArgs(argv) {
  return Object.fromEntries(argv.slice(2).reduce(
    (acc, a, i, all) => (a.startsWith('--') ? [...acc, [a.slice(2), all[i + 1]]] : acc), []));
}

// Starts `server`; resolves to {port, base, exited(), Stop()} once it printed its listening line;
// exited() is null while it runs, else how it ended.
export async function StartServer(server) {
  const dir = mkdtempSync(join(tmpdir(), 'semnav_node_test_'));
  const child = spawn(server, ['--port', '0', '--db', join(dir, 't.db')],
    { stdio: ['ignore', 'pipe', 'inherit'] });
  let out = '';
  let exited = null;
  child.on('exit', (code, signal) => { exited = `code ${code}, signal ${signal}`; });
  const port = await new Promise((resolve, reject) => {
    const timer = setTimeout(() => reject(new Error('no listening line; output: ' + out)), kStartupTimeoutMs);
    child.stdout.on('data', d => {
      out += d;
      const m = out.match(/semnav-server listening on http:\/\/127\.0\.0\.1:(\d+)\//);
      if (m) { clearTimeout(timer); resolve(Number(m[1])); }
    });
    child.on('exit', code => reject(new Error(`server exited (${code}); output: ${out}`)));
  });
  child.stdout.resume();
  return {
    port,
    base: `http://127.0.0.1:${port}`,
    exited: () => exited,
    async Stop() {
      if (child.exitCode === null) {
        child.kill('SIGTERM');
        await new Promise(r => child.on('exit', r));
      }
      rmSync(dir, { recursive: true, force: true });
    },
  };
}

// The server's sim clock against a budget of `simS` seconds of sim time from the first Check().
// Check() resolves to null while within it, else to what went wrong: the budget spent (Spent()),
// the sim clock standing still for kHangMs of wall time (a hung server), or the server gone.
export function SimBudget(server, simS) {
  let t0 = null, t = null, moved = Date.now();
  const spent = () => t !== null && t - t0 > simS;
  return {
    async Check() {
      if (server.exited()) return `the server exited (${server.exited()})`;
      // Unanswered (a hung server) counts as no sim time passing.
      const h = await fetch(`${server.base}/api/v1/health`, { signal: AbortSignal.timeout(kHangMs) })
        .then(r => r.json()).catch(() => null);
      if (h && h.sim_time !== t) { t = h.sim_time; moved = Date.now(); }
      if (t0 === null) t0 = t;
      if (spent()) return `more than ${simS} s of sim time passed`;
      if (Date.now() - moved > kHangMs) {
        return `hung: no sim time passed for ${kHangMs / 1000} s of wall time (the safety net, not a speed check; ` +
          `sim_time ${t})`;
      }
      return null;
    },
    Spent: spent,
    // Sim seconds between the first and the last Check().
    Elapsed: () => (t0 === null ? 0 : t - t0),
  };
}

// Waits until `pred()` (async) is truthy and resolves to its value, or to false once `simS`
// seconds of sim time have passed; throws when the server hangs or exits (`what` names the wait).
export async function WaitSim(server, pred, simS, what) {
  const budget = SimBudget(server, simS);
  for (;;) {
    const v = await pred();
    if (v) return v;
    const problem = await budget.Check();
    if (problem && budget.Spent()) return false;
    if (problem) throw new Error(`waiting for ${what}: ${problem}`);
    await Sleep(200);
  }
}
