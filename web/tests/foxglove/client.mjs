// Foxglove's own protocol client (@foxglove/ws-protocol) against a station's Foxglove port, for
// tests/test_foxglove_live.py: `node client.mjs URL PLAN`, PLAN a JSON object
//
//   {"subscribe": ["/telemetry", ...], "count": 3,        first `count` messages of each topic
//    "set": [{"name": ..., "value": ..., "id": ...}],     one setParameters each, in order, after them
//    "get": ["gains.depth.b_p", ...], "timeout_ms": 15000}
//
// It prints one JSON object: the server's info, the channels advertised, each topic's messages
// decoded (JSON channels parsed; protobuf ones decoded from their own descriptor and checked
// against Foxglove's published schemas), and the statuses and parameter values answered.
import wsProtocol from "@foxglove/ws-protocol";
import WebSocket from "ws";
import { decoder, problems } from "./validate.mjs";

const { FoxgloveClient } = wsProtocol;

const [url, planText] = process.argv.slice(2);
const plan = { subscribe: [], count: 1, set: [], get: [], timeout_ms: 15000, ...JSON.parse(planText ?? "{}") };
const out = { serverInfo: null, channels: [], messages: {}, problems: {}, statuses: [], parameterValues: [] };
const done = (extra = {}) => {
  process.stdout.write(JSON.stringify({ ...out, ...extra }) + "\n");
  process.exit(0);
};
setTimeout(() => done({ timeout: true }), plan.timeout_ms);

const ws = new WebSocket(url, [FoxgloveClient.SUPPORTED_SUBPROTOCOL]);
ws.on("unexpected-response", (_req, res) => done({ http_status: res.statusCode }));
const client = new FoxgloveClient({ ws });
const subs = new Map(); // subscription id -> {topic, decode}
const text = new TextDecoder();
let answersDue = 0;

function wanted() {
  return plan.subscribe.every((t) => (out.messages[t] ?? []).length >= plan.count);
}

function afterMessages() {
  for (const s of subs.keys()) client.unsubscribe(s);
  subs.clear();
  answersDue = plan.set.length + (plan.get.length ? 1 : 0);
  if (answersDue === 0) done();
  for (const p of plan.set) client.setParameters([{ name: p.name, value: p.value }], p.id);
  if (plan.get.length) client.getParameters(plan.get, "get");
}

function answered() {
  answersDue -= 1;
  if (answersDue <= 0) done();
}

client.on("serverInfo", (info) => { out.serverInfo = info; });
client.on("status", (s) => { out.statuses.push(s); if (subs.size === 0 && answersDue > 0) answered(); });
client.on("parameterValues", (v) => { out.parameterValues.push(v); answered(); });
client.on("close", (e) => done({ closed: e.code ?? true }));
client.on("advertise", (channels) => {
  for (const c of channels) {
    out.channels.push({ topic: c.topic, encoding: c.encoding, schemaName: c.schemaName, schemaEncoding: c.schemaEncoding });
    if (!plan.subscribe.includes(c.topic)) continue;
    let decode;
    if (c.encoding === "json") decode = (bytes) => JSON.parse(text.decode(bytes));
    else if (c.encoding === "protobuf") decode = decoder(c.schemaName, Buffer.from(c.schema, "base64"));
    else decode = () => ({ undecodable: c.encoding });
    subs.set(client.subscribe(c.id), { topic: c.topic, decode, schemaName: c.schemaName, protobuf: c.encoding === "protobuf" });
  }
  if (plan.subscribe.length === 0) afterMessages();
});
client.on("message", ({ subscriptionId, data }) => {
  const s = subs.get(subscriptionId);
  if (!s) return;
  const list = (out.messages[s.topic] ??= []);
  if (list.length >= plan.count) return;
  const msg = s.decode(new Uint8Array(data.buffer, data.byteOffset, data.byteLength));
  list.push(msg);
  if (s.protobuf) (out.problems[s.topic] ??= []).push(...problems(s.schemaName, msg));
  if (wanted()) afterMessages();
});
