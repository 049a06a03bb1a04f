// Foxglove's own client code against the suite's live view (tests/system/view.rs): connects with
// @foxglove/ws-protocol's FoxgloveClient, lists the channels, subscribes to the ones named, and
// decodes every message with @foxglove/rosmsg2-serialization from the channel's ros2msg schema.
// Prints one JSON line, after SECONDS or when the server closes the connection: the channels,
// the services, and per subscribed topic the count, the rate from its first message to its last
// and the first and last messages decoded; `call:NAME` calls that service (an
// empty request) a second after connecting and records its decoded response. The parameter
// panel's requests, a second after connecting: `params:` gets every parameter, `params:NAME,...`
// the named ones; `set:NAME=JSON[@TYPE]` sets one (TYPE the protocol's hint, float64) half a
// second later. The server's answers are under `parameters` and `sets`, its status messages
// (where a refusal's reason comes) under `statuses`; `paramsat:S` sends them S seconds after
// connecting instead of 1.
// A topic `*` subscribes to every channel.
//   node view_client.mjs ws://127.0.0.1:8765 SECONDS TOPIC... [call:SERVICE] [params:...] [set:...]
// CommonJS packages: their default export holds the names.
import wsProtocol from "@foxglove/ws-protocol";
import rosmsg from "@foxglove/rosmsg";
import serialization from "@foxglove/rosmsg2-serialization";
import WebSocket from "ws";

const { FoxgloveClient } = wsProtocol;
const { parse } = rosmsg;
const { MessageReader, MessageWriter } = serialization;

const [url, secondsArg, ...names] = process.argv.slice(2);
const special = (n) => ["call:", "params:", "set:", "paramsat:"].some((p) => n.startsWith(p));
// When the parameter requests go, in seconds after connecting (`paramsat:S`; 1 by default).
const paramsAt = 1000 * Number(names.find((n) => n.startsWith("paramsat:"))?.slice(9) ?? 1);
const topics = names.filter((n) => !special(n));
const gets = names.filter((n) => n.startsWith("params:")).map((n) => n.slice(7));
const sets = names.filter((n) => n.startsWith("set:")).map((n) => {
  const [name, rest] = n.slice(4).split("=");
  const [json, type] = rest.split("@");
  return { name, value: JSON.parse(json), ...(type ? { type } : {}) };
});
const calls = names.filter((n) => n.startsWith("call:")).map((n) => n.slice(5));
const seconds = Number(secondsArg);
// The SDK's server speaks foxglove.sdk.v1; the client library's own name beside it.
const ws = new WebSocket(url, ["foxglove.sdk.v1", FoxgloveClient.SUPPORTED_SUBPROTOCOL]);
const client = new FoxgloveClient({ ws });
const channels = [];
const subs = new Map(); // subscription id -> {topic, reader, count, first, firstAt, lastAt}
const result = {
  subprotocol: null, server: null, capabilities: [], channels, services: [], calls: {}, topics: {},
  parameters: {}, sets: {}, statuses: [], errors: [],
};
const pending = new Map(); // call id -> {name, reader}

client.on("error", (e) => result.errors.push(String(e?.message ?? e)));
client.on("open", () => (result.subprotocol = ws.protocol));
client.on("serverInfo", (info) => {
  result.server = info.name;
  result.capabilities = info.capabilities;
  gets.forEach((g, i) => setTimeout(() => client.getParameters(g ? g.split(",") : [], `get:${g}`), paramsAt + 10 * i));
  sets.forEach((p, i) => setTimeout(() => client.setParameters([p], `set:${p.name}`), paramsAt + 500 + 500 * i));
});
client.on("status", ({ level, message }) => result.statuses.push({ level, message }));
client.on("parameterValues", ({ parameters, id }) => {
  if (id?.startsWith("get:")) result.parameters[id.slice(4) || "*"] = parameters;
  else if (id?.startsWith("set:")) result.sets[id.slice(4)] = parameters;
});
client.on("advertiseServices", (services) => {
  for (const sv of services) {
    result.services.push({ name: sv.name, type: sv.type });
    if (!calls.includes(sv.name)) continue;
    const req = sv.request ?? {};
    const res = sv.response ?? {};
    // The spec's request/response objects, or its older requestSchema/responseSchema.
    const writer = new MessageWriter(parse(req.schema ?? sv.requestSchema ?? "", { ros2: true }));
    const reader = new MessageReader(parse(res.schema ?? sv.responseSchema ?? "", { ros2: true }));
    setTimeout(() => {
      const callId = pending.size + 1;
      pending.set(callId, { name: sv.name, reader });
      const bytes = writer.writeMessage({});
      const data = new DataView(bytes.buffer, bytes.byteOffset, bytes.byteLength);
      client.sendServiceCallRequest({ serviceId: sv.id, callId, encoding: "cdr", data });
    }, 1000);
  }
});
client.on("serviceCallResponse", ({ callId, data }) => {
  const p = pending.get(callId);
  if (!p) return;
  try {
    result.calls[p.name] = p.reader.readMessage(new Uint8Array(data.buffer, data.byteOffset, data.byteLength));
  } catch (e) {
    result.errors.push(`${p.name}: response: ${e.message}`);
  }
});
client.on("serviceCallFailure", ({ callId, message }) => {
  const p = pending.get(callId);
  result.calls[p?.name ?? callId] = { failure: message };
});
client.on("advertise", (advertised) => {
  for (const ch of advertised) {
    // The top-level fields of its type, as the panels' message paths name them.
    let fields = [];
    try {
      fields = parse(ch.schema, { ros2: true })[0].definitions.filter((d) => !d.isConstant).map((d) => d.name);
    } catch (e) {
      result.errors.push(`${ch.topic}: schema: ${e.message}`);
    }
    channels.push({ topic: ch.topic, encoding: ch.encoding, schemaName: ch.schemaName, schemaEncoding: ch.schemaEncoding, fields });
    if (!topics.includes(ch.topic) && !topics.includes("*")) continue;
    let reader = null;
    try {
      reader = new MessageReader(parse(ch.schema, { ros2: true }));
    } catch (e) {
      result.errors.push(`${ch.topic}: schema: ${e.message}`);
    }
    const id = client.subscribe(ch.id);
    subs.set(id, { topic: ch.topic, reader, count: 0, first: null, last: null, firstAt: null, lastAt: null });
  }
});
client.on("message", ({ subscriptionId, data }) => {
  const s = subs.get(subscriptionId);
  if (!s) return;
  const now = Date.now();
  s.count += 1;
  s.firstAt ??= now;
  s.lastAt = now;
  if (s.reader) {
    try {
      const bytes = new Uint8Array(data.buffer, data.byteOffset, data.byteLength);
      s.last = s.reader.readMessage(bytes);
      s.first ??= s.last;
    } catch (e) {
      if (s.first === null) result.errors.push(`${s.topic}: decode: ${e.message}`);
      s.first ??= {};
    }
  }
});

// At the end of the window, or when the server closes the connection (the session ended).
let finished = false;
function finish() {
  if (finished) return;
  finished = true;
  for (const s of subs.values()) {
    // From its first message to its last: a secured match, or a stream that starts later in
    // the session, is not counted as a slow rate.
    const span = s.count > 1 ? (s.lastAt - s.firstAt) / 1000 : 0;
    result.topics[s.topic] = {
      count: s.count,
      rate_hz: span > 0 ? (s.count - 1) / span : 0,
      first: s.first,
      // The URDF's text once is enough.
      last: s.topic === "/robot_description" ? null : s.last,
    };
  }
  client.close();
  // Exit once written: a pipe's write is asynchronous, and exit cuts a long line short.
  const line = JSON.stringify(result, (_k, v) => (typeof v === "bigint" ? Number(v) : v));
  process.stdout.write(`${line}\n`, () => process.exit(0));
}
client.on("close", finish);
setTimeout(finish, seconds * 1000);
