// The WebSocket stream against openapi.yaml: every message a client gets from /api/v1/stream
// while the server runs through e-stop, follow, cancel and labeling must validate against the
// spec's StateMessage or EventMessage schema (by `type`), with Ajv (OpenAPI 3.0 `nullable`).
//
//   node --experimental-websocket stream.test.mjs --server build/server/semnav-server --spec openapi.yaml
import { readFileSync } from 'node:fs';
import Ajv from 'ajv';
import yaml from 'js-yaml';

import { ParseArgs, StartServer, WaitSim } from './live_server.mjs';

const args = ParseArgs(process.argv);
const spec = yaml.load(readFileSync(args.spec, 'utf8'));
// The schemas as one document, refs as in the spec (#/components/schemas/X).
const ajv = new Ajv({ strict: false, allErrors: true });
ajv.addSchema({ $id: 'openapi', components: spec.components });
const validators = {
  state: ajv.compile({ $ref: 'openapi#/components/schemas/StateMessage' }),
  event: ajv.compile({ $ref: 'openapi#/components/schemas/EventMessage' }),
};
// What the run must have seen; bounds in sim time on the tracker confirming the user, on the
// follow task running and on the events of the commands arriving.
const kNeeded = ['state', 'event estop_engaged', 'event task_update', 'event labeling_update'];
const kTrackedSimS = 30, kEventsSimS = 10, kFollowSimS = 1;

let passed = 0, failed = 0;
const seen = {};  // type or event name -> count
const server = await StartServer(args.server);
const base = `http://127.0.0.1:${server.port}`;
const post = (path, body) => fetch(base + path, {
  method: 'POST', body: body === undefined ? undefined : JSON.stringify(body),
  headers: body === undefined ? {} : { 'Content-Type': 'application/json' },
}).then(r => r.json());
try {
  const ws = new WebSocket(`ws://127.0.0.1:${server.port}/api/v1/stream`);
  ws.onmessage = e => {
    const m = JSON.parse(e.data);
    const validate = validators[m.type];
    const key = m.type === 'event' ? `event ${m.event}` : String(m.type);
    seen[key] = (seen[key] ?? 0) + 1;
    if (validate && validate(m)) { ++passed; return; }
    ++failed;
    if (failed <= 10) {
      console.log(`FAIL ${key}: ${validate ? ajv.errorsText(validate.errors) : 'unknown type'}\n  ${e.data.slice(0, 300)}`);
    }
  };
  await new Promise((resolve, reject) => { ws.onopen = resolve; ws.onerror = () => reject(new Error('ws connect failed')); });
  // Let the tracker confirm the user, then make events of each kind.
  if (!await WaitSim(server, async () => (await (await fetch(base + '/api/v1/state')).json()).people?.length, kTrackedSimS,
    'a tracked person')) console.log(`no tracked person within ${kTrackedSimS} s of sim time: following anyway`);
  await post('/api/v1/estop');
  await fetch(base + '/api/v1/estop', { method: 'DELETE' });
  const task = await post('/api/v1/tasks', { type: 'follow' });
  // The follow task runs for a while (its state messages carry its feedback).
  await WaitSim(server, () => false, kFollowSimS, 'the follow task to run');
  await post(`/api/v1/tasks/${task.id}/cancel`);
  const session = await post('/api/v1/labeling', { label: 'Stream Test' });
  await post(`/api/v1/labeling/${session.id}/cancel`);
  // Until a message of each kind has come (checked below), and a few more states after.
  await WaitSim(server, () => kNeeded.every(k => seen[k]), kEventsSimS, 'a message of each kind');
  const states = seen.state ?? 0;
  await WaitSim(server, () => (seen.state ?? 0) >= states + 3, kEventsSimS, 'three more states');
  ws.close();
} finally {
  await server.Stop();
}
console.log('stream: messages by kind ' + JSON.stringify(seen));
for (const need of kNeeded) {
  if (seen[need]) ++passed;
  else { ++failed; console.log(`FAIL no "${need}" message seen`); }
}
console.log(`stream: ${passed} passed, ${failed} failed`);
process.exit(failed === 0 ? 0 : 1);
