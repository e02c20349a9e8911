#!/usr/bin/env node
// Two robots, one building: two semnav-servers on the simulated office share one PostgreSQL
// database (a throw-away server, semnav-pg-test-server). A landmark named in robot A's viewer
// (tap it on the map, Rename) appears, with its name, on robot B's map in B's viewer, and B's
// "Go to" list offers it; clearing the name on A clears it on B.
//   node fleet.test.mjs --server <semnav-server> --pg-server <semnav-pg-test-server>
//        --artifacts <dir> [--web-root <dir>]
// Exit code 77 (CTest: skipped) when PostgreSQL's server programs are not installed.
import { spawn } from 'node:child_process';
import path from 'node:path';
import {
  artifacts, check, clientPoint, fail, finish, flag, getJson, newContext, nextFrames, Server, test, tmp, waitLive,
  waitSim, watchPage, WAIT_MS,
} from './harness.mjs';

const pgServerPath = flag('--pg-server');
// Sim-time bounds: the first landmarks come with the first keyframes; a label reaches the other
// robot through NOTIFY, its change feed and its map snapshot (about 0.1 s on an idle machine).
const MAP_S = 60, SHARE_S = 2;

// Starts the throw-away PostgreSQL server; resolves {proc, url}. Its stdin stays a pipe of this
// process: when this test exits, however, the pipe closes and the server stops.
function startPostgres() {
  return new Promise((resolve, reject) => {
    const proc = spawn(pgServerPath, ['building'], { stdio: ['pipe', 'pipe', 'pipe'] });
    let out = '', err = '';
    const timer = setTimeout(() => reject(new Error(`PostgreSQL did not start in time:\n${out}${err}`)), 120000);
    proc.stdout.on('data', (d) => {
      out += d;
      const m = out.match(/^database building (\S+)$/m);
      if (m && /^ready$/m.test(out)) { clearTimeout(timer); resolve({ proc, url: m[1] }); }
    });
    proc.stderr.on('data', (d) => { err += d; });
    proc.on('exit', (code) => { clearTimeout(timer); reject(Object.assign(new Error(`${out}${err}`), { code })); });
  });
}

async function stopPostgres(pg) {
  if (!pg || pg.proc.exitCode !== null) return;
  const exited = new Promise((r) => pg.proc.once('exit', r));
  pg.proc.stdin.end();
  await exited;
}

let pg = null;
try {
  pg = await startPostgres();
} catch (e) {
  if (e.code === 77) {
    console.log(`skipped: ${e.message.trim()}`);
    process.exit(77);
  }
  fail(`start PostgreSQL: ${e.message}`);
  finish();
}
console.log(`postgres: ${pg.url.replace(/:[^:@/]*@/, '@')}`);

// Each robot has its own outbox file (where writes wait while the database is away; a second
// server on one file is refused).
const robots = ['fleet-a', 'fleet-b'].map((name) =>
  new Server(name, ['--realtime-factor', '1', '--db-outbox', path.join(tmp, `${name}.outbox.db`)]));
for (const r of robots) r.db = pg.url;
const [a, b] = robots;
let context = null;
try {
  const baseA = await a.start();
  // B starts once A has mapped: it restores A's landmarks from the shared database.
  const first = await waitSim(baseA, async () => {
    const l = (await getJson(baseA, '/api/v1/landmarks?kind=line')).landmarks;
    return l.length >= 2 ? l : null;
  }, MAP_S);
  check(first, `robot A mapped no wall lines within ${MAP_S} s of sim time`);
  const baseB = await b.start();
  console.log(`robots: A ${baseA}, B ${baseB}`);
  context = await newContext('fleet', { viewport: { width: 1280, height: 800 } });
  const pageA = context.pages()[0] || await context.newPage();
  const pageB = await context.newPage();
  const problems = [...watchPage(pageA, 'robot A'), ...watchPage(pageB, 'robot B')];

  await test('fleet: a landmark named in robot A\'s viewer is named on robot B\'s map and in its Go to list', async () => {
    await pageA.goto(baseA + '/', { waitUntil: 'load' });
    await pageB.goto(baseB + '/', { waitUntil: 'load' });
    await waitLive(pageA);
    await waitLive(pageB);
    // A wall line both robots have: same id, same place.
    const onB = new Map((await getJson(baseB, '/api/v1/landmarks?kind=line')).landmarks.map((l) => [l.id, l]));
    const mid = (l) => ({ x: (l.line.from[0] + l.line.to[0]) / 2, y: (l.line.from[1] + l.line.to[1]) / 2 });
    const line = (await getJson(baseA, '/api/v1/landmarks?kind=line')).landmarks
      .filter((l) => onB.has(l.id) && Math.hypot(mid(l).x - mid(onB.get(l.id)).x, mid(l).y - mid(onB.get(l.id)).y) < 0.3)
      .sort((p, q) => Math.hypot(q.line.to[0] - q.line.from[0], q.line.to[1] - q.line.from[1]) -
        Math.hypot(p.line.to[0] - p.line.from[0], p.line.to[1] - p.line.from[1]))[0];
    check(line, 'no wall line is on both robots\' maps');
    await pageA.waitForFunction((id) => window.semnav.landmarks && window.semnav.landmarks.landmarks.some((l) => l.id === id),
      line.id, { timeout: WAIT_MS });
    await pageB.waitForFunction((id) => window.semnav.landmarks && window.semnav.landmarks.landmarks.some((l) => l.id === id),
      line.id, { timeout: WAIT_MS });
    await pageA.click('#fit');
    await nextFrames(pageA);
    const at = await clientPoint(pageA, mid(line).x, mid(line).y);
    await pageA.mouse.click(at.x, at.y);
    await pageA.waitForSelector('#lm-details:not([hidden])', { timeout: WAIT_MS });
    const id = await pageA.evaluate(() => window.semnav.selected);
    check(id === line.id, `the click on line ${line.id} selected landmark ${id}`);
    check(!(await getJson(baseB, `/api/v1/landmarks/${id}`)).label, `landmark ${id} is labeled on B before A names it`);

    await pageA.fill('#lm-label', 'Corridor');
    const t0 = Date.now();
    await pageA.click('#lm-save');
    await pageA.waitForFunction((lid) => window.semnav.landmarks.landmarks.some((l) => l.id === lid && l.label === 'Corridor'),
      id, { timeout: WAIT_MS });
    const onPageB = (s, lid) => window.semnav.landmarks && window.semnav.landmarks.landmarks.some((l) => l.id === lid && l.label === 'Corridor') &&
      [...document.querySelectorAll('#goto-labels option')].some((o) => o.value === 'Corridor') &&
      window.semnav.drawnLabels.some((d) => d.kind === 'landmark' && d.text === 'Corridor');
    const shown = await waitSim(pageB, onPageB, SHARE_S, id);
    console.log(`     robot A named line ${id} "Corridor"; robot B's viewer showed it ${shown ? `${Date.now() - t0} ms (wall) after A's click` : 'never'}`);
    await pageB.screenshot({ path: path.join(artifacts, 'fleet-robot-b.png') });
    check(shown, `robot B's viewer did not show "Corridor" on line ${id} within ${SHARE_S} s of sim time`);
    const onApiB = await getJson(baseB, `/api/v1/landmarks/${id}`);
    check(onApiB.label === 'Corridor', `robot B's API has landmark ${id} labeled "${onApiB.label}"`);
    check(/known: .*Corridor/.test(await pageB.textContent('#goto-known')), 'B\'s Go to section does not name Corridor');

    // Clear label on A: gone on B.
    await pageA.click('#lm-clear');
    await pageA.waitForFunction((lid) => window.semnav.landmarks.landmarks.some((l) => l.id === lid && !l.label), id, { timeout: WAIT_MS });
    const cleared = await waitSim(pageB, (s, lid) => window.semnav.landmarks.landmarks.some((l) => l.id === lid && !l.label) &&
      ![...document.querySelectorAll('#goto-labels option')].some((o) => o.value === 'Corridor'), SHARE_S, id);
    check(cleared, `robot B still shows "Corridor" ${SHARE_S} s of sim time after A cleared it`);
    check(problems.length === 0, problems.join('; '));
  });
} catch (e) {
  fail(`fleet: ${e.stack || e}`);
} finally {
  if (context) await context.close().catch(() => {});
  for (const r of robots) await r.stop();
  await stopPostgres(pg);
}
finish(`robot A:\n${a.tail()}\nrobot B:\n${b.tail()}`);
