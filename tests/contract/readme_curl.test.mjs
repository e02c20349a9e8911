// Runs the documented curl sessions verbatim against a live semnav-server (built-in office
// simulation) and checks every command's output against the document (docs/api.md).
//
// The sessions are the ```console blocks of the --doc file, in order, in one bash process (variables
// carry over): a `$ ` line is a command, the lines under it up to the next command are what it
// must print (`...` matches any text within a line), `# ` lines are comments. Each command must
// exit 0 within kCommandSimS of the server's sim time. The server runs with its defaults on a
// free port and a fresh database; BASE points at it. Before the first block the harness waits
// (bounded in sim time) for what a user of `make run` waits for: a tracked person and a mapped
// plane. With --prism and --spec the
// commands go through `prism proxy --errors` (openapi.yaml), so the documented requests and the
// answers they get are checked against the contract too; any error Prism logs fails the run.
//
//   node readme_curl.test.mjs --server build/server/semnav-server --doc docs/api.md \
//     [--prism tests/contract/node_modules/.bin/prism --spec openapi.yaml]
import { spawn } from 'node:child_process';
import { readFileSync } from 'node:fs';
import net from 'node:net';
import { relative } from 'node:path';

import { ParseArgs, SimBudget, StartServer, WaitSim } from './live_server.mjs';

const args = ParseArgs(process.argv);
// Bounds in sim time (a loaded 2-core machine runs the simulation at 0.06-0.2x real time): a
// command, the longest being the go_to session's poll until the robot arrives (it aborts by
// itself after 15 s without getting closer); the office's first tracked person and mapped plane.
const kCommandSimS = 120;
const kOfficeSimS = 30;
// Prism's start (it loads the whole spec) in wall time: 8-18 s on a loaded 2-core machine, over
// 60 s with two more busy processes beside it. Only catches a Prism that never starts.
const kPrismStartupMs = 300_000;

// The console blocks of a Markdown file as [{line, command, expected: [lines]}]; `name` is the
// file's name for messages.
export function ParseSessions(markdown, name) {
  const steps = [];
  const lines = markdown.split('\n');
  let inBlock = false;
  for (let i = 0; i < lines.length; ++i) {
    const l = lines[i];
    if (!inBlock) {
      if (l.trim() === '```console') inBlock = true;
      continue;
    }
    if (l.trim() === '```') { inBlock = false; continue; }
    if (l.startsWith('$ ')) steps.push({ line: i + 1, command: l.slice(2), expected: [] });
    else if (l.startsWith('# ') || l === '#') continue;
    else if (steps.length) steps[steps.length - 1].expected.push(l);
    else throw new Error(`${name}:${i + 1}: output before any command`);
  }
  return steps;
}

function Matches(expected, actual) {
  const re = new RegExp('^' + expected.split('...').map(p => p.replace(/[.*+?^${}()|[\]\\]/g, '\\$&')).join('.*') + '$');
  return re.test(actual);
}

// `prism proxy --errors spec upstream` on a free port; resolves to {child, port, log()}.
async function StartPrism(prism, spec, upstream) {
  const port = await new Promise(resolve => {
    const srv = net.createServer().listen(0, '127.0.0.1', () => {
      const p = srv.address().port;
      srv.close(() => resolve(p));
    });
  });
  const child = spawn(prism, ['proxy', '--errors', '-h', '127.0.0.1', '-p', String(port), spec, upstream],
    { stdio: ['ignore', 'pipe', 'pipe'] });
  let out = '';
  child.stdout.on('data', d => { out += d; });
  child.stderr.on('data', d => { out += d; });
  await new Promise((resolve, reject) => {
    const deadline = Date.now() + kPrismStartupMs;
    const poll = setInterval(() => {
      if (out.includes('Prism is listening')) { clearInterval(poll); resolve(); }
      else if (child.exitCode !== null || Date.now() > deadline) {
        clearInterval(poll);
        child.kill('SIGTERM');
        reject(new Error(`prism did not start (${child.exitCode !== null ? `exit code ${child.exitCode}` : `in ${kPrismStartupMs / 1000} s`}); output:\n` + out));
      }
    }, 50);
  });
  let taken = 0;
  // Log lines since the last call.
  const log = () => { const l = out.slice(taken); taken = out.length; return l.split('\n').filter(x => x); };
  log();
  return { child, port, log };
}

function Sleep(ms) { return new Promise(r => setTimeout(r, ms)); }

async function WaitForTheOffice(server) {
  const ready = await WaitSim(server, async () => {
    const state = await (await fetch(`${server.base}/api/v1/state`)).json();
    const map = await (await fetch(`${server.base}/api/v1/landmarks?kind=plane`)).json();
    return state.people?.length > 0 && map.landmarks?.length > 0;
  }, kOfficeSimS, 'a tracked person and a mapped plane');
  if (!ready) throw new Error(`no tracked person and mapped plane within ${kOfficeSimS} s of sim time`);
}

// One bash process; Run(command, budget) resolves to {output, rc}, or to {output, rc: -1,
// timedOut} with what went wrong once budget.Check() (polled while the command runs) says so.
function Shell(env) {
  // Its own process group, so that Close() also ends a command still running (one that did not end).
  const bash = spawn('bash', ['--norc', '--noprofile'], { env, stdio: ['pipe', 'pipe', 'pipe'], detached: true });
  let buffer = '';
  let waiting = null;
  const onData = d => {
    buffer += d;
    const m = buffer.match(/\n?<<<readme-curl rc=(\d+)>>>\n/);
    if (m && waiting) {
      const output = buffer.slice(0, m.index);
      buffer = buffer.slice(m.index + m[0].length);
      const w = waiting;
      waiting = null;
      w({ output, rc: Number(m[1]) });
    }
  };
  bash.stdout.on('data', onData);
  bash.stderr.on('data', onData);
  return {
    Run(command, budget) {
      return new Promise(resolve => {
        let done = false;
        waiting = r => { done = true; resolve(r); };
        bash.stdin.write(`{ ${command}\n} 2>&1; printf '\\n<<<readme-curl rc=%d>>>\\n' $?\n`);
        (async () => {
          while (!done) {
            await Sleep(250);
            const problem = done ? null : await budget.Check();
            if (problem && !done) {
              done = true;
              waiting = null;
              resolve({ output: buffer, rc: -1, timedOut: problem });
            }
          }
        })();
      });
    },
    Close() { process.kill(-bash.pid, 'SIGKILL'); },
  };
}

async function Main() {
  if (!args.doc) throw new Error('usage: readme_curl.test.mjs --server FILE --doc FILE.md [--prism FILE --spec FILE]');
  const doc = relative(process.cwd(), args.doc) || args.doc;
  const steps = ParseSessions(readFileSync(args.doc, 'utf8'), doc);
  if (steps.length === 0) throw new Error('no ```console blocks in ' + args.doc);
  const server = await StartServer(args.server);
  const port = server.port;
  const direct = server.base;
  let passed = 0, failed = 0;
  const t0 = Date.now();
  let prism = null;
  try {
    if (args.prism) {
      prism = await StartPrism(args.prism, args.spec, direct);
      console.log(`readme_curl: prism proxy on :${prism.port} up after ${((Date.now() - t0) / 1000).toFixed(1)} s`);
    }
    await WaitForTheOffice(server);
    console.log(`readme_curl: server on :${port}, office ready after ${((Date.now() - t0) / 1000).toFixed(1)} s`);
    const base = prism ? `http://127.0.0.1:${prism.port}` : direct;
    const shell = Shell({ ...process.env, BASE: base });
    for (const step of steps) {
      const s0 = Date.now();
      const budget = SimBudget(server, kCommandSimS);
      await budget.Check();  // the sim time it starts at
      const r = await shell.Run(step.command, budget);
      const actual = r.output.replace(/\n+$/, '').split('\n').filter((l, i, a) => !(a.length === 1 && l === ''));
      const problems = [];
      if (r.timedOut) problems.push(`did not end: ${r.timedOut}`);
      else if (r.rc !== 0) problems.push(`exit status ${r.rc}`);
      if (actual.length !== step.expected.length || !step.expected.every((e, i) => Matches(e, actual[i])))
        problems.push(`expected:\n    ${step.expected.join('\n    ')}\n  got:\n    ${actual.join('\n    ')}`);
      if (prism) {
        await Sleep(100);  // Prism logs asynchronously
        for (const l of prism.log()) if (l.includes('\u2716') || l.includes('\u26a0')) problems.push('prism: ' + l);
      }
      const secs = `${((Date.now() - s0) / 1000).toFixed(1)} s, ${budget.Elapsed().toFixed(1)} s sim`;
      if (problems.length) {
        ++failed;
        console.log(`FAIL ${doc}:${step.line} (${secs}) $ ${step.command}\n  ${problems.join('\n  ')}`);
        if (r.timedOut) break;  // the shell is still busy: the rest cannot run
      } else {
        ++passed;
        console.log(`ok   ${doc}:${step.line} (${secs}) $ ${step.command}`);
      }
    }
    shell.Close();
  } finally {
    if (prism) prism.child.kill('SIGTERM');
    await server.Stop();
  }
  console.log(`readme_curl: ${((Date.now() - t0) / 1000).toFixed(1)} s`);
  console.log(`readme_curl: ${passed} passed, ${failed} failed`);
  process.exit(failed === 0 && passed === steps.length ? 0 : 1);
}

Main().catch(e => { console.error('readme_curl:', e.message); console.log('readme_curl: 0 passed, 1 failed'); process.exit(1); });
