// Bad clients of the live view (tests/system/view.rs), on the `ws` package Foxglove's client
// library runs on, speaking the protocol by hand where a well-behaved library would not:
//  - a stalled client subscribes to every channel, then stops reading its socket;
//  - a rude client sends malformed text, an unknown op, binary garbage, subscriptions to an
//    unknown channel id and a call of an unknown service id, then subscribes to /joint_states
//    and counts what it still gets;
//  - EXTRA more clients connect once those two are in, to meet the cap on clients.
// Prints one JSON line: what the rude client was told (status messages, service call failures),
// its /joint_states count and rate after the abuse, whether it stayed connected, and each extra
// client's fate (connected, or the HTTP status and body it was refused with).
//   node view_abuse.mjs ws://127.0.0.1:8765 SECONDS EXTRA
import WebSocket from "ws";

const [url, secondsArg, extraArg] = process.argv.slice(2);
const seconds = Number(secondsArg);
const extra = Number(extraArg ?? 0);
const PROTOCOLS = ["foxglove.sdk.v1", "foxglove.websocket.v1"];
const result = { stalled: {}, rude: { told: [], failures: [], count: 0, rate_hz: 0, open: false }, extra: [] };

/// A connection, and the channels its server advertises first. The listener is there before the
/// handshake ends: the advertisement may come in the handshake's own segment.
function open(name) {
  return new Promise((resolve, reject) => {
    const ws = new WebSocket(url, PROTOCOLS);
    ws.on("message", (data, binary) => {
      if (binary) return;
      const m = JSON.parse(data.toString());
      if (m.op === "advertise") resolve({ ws, channels: m.channels });
    });
    ws.once("error", (e) => reject(new Error(`${name}: ${e.message}`)));
  });
}

const { ws: stalled, channels: stalledChannels } = await open("stalled");
stalled.send(JSON.stringify({
  op: "subscribe",
  subscriptions: stalledChannels.map((c, i) => ({ id: i + 1, channelId: c.id })),
}));
// Its socket is read no more: the server's writes to it back up.
setTimeout(() => stalled._socket.pause(), 200);
result.stalled.subscribed = stalledChannels.length;

const { ws: rude, channels: rudeChannels } = await open("rude");
const joint = rudeChannels.find((c) => c.topic === "/joint_states");
let firstAt = null;
let lastAt = null;
rude.on("message", (data, binary) => {
  if (binary) {
    // Opcode 1: message data, of the one subscription it makes (id 7).
    if (data[0] === 1 && data.readUInt32LE(1) === 7) {
      result.rude.count += 1;
      firstAt ??= Date.now();
      lastAt = Date.now();
    }
    return;
  }
  const m = JSON.parse(data.toString());
  if (m.op === "status") result.rude.told.push(m.message);
  if (m.op === "serviceCallFailure") result.rude.failures.push(m.message);
});
rude.send("{ this is not json");
rude.send(JSON.stringify({ op: "no_such_op" }));
rude.send(JSON.stringify({ op: "subscribe", subscriptions: [{ id: 5, channelId: 987654 }] }));
rude.send(JSON.stringify({ op: "unsubscribe", subscriptionIds: [424242] }));
rude.send(Buffer.from([0xff, 1, 2, 3]));
// A service call request (opcode 2) to service id 999999.
const call = Buffer.alloc(1 + 4 + 4 + 4 + 3 + 4);
call.writeUInt8(2, 0);
call.writeUInt32LE(999999, 1);
call.writeUInt32LE(1, 5);
call.writeUInt32LE(3, 9);
call.write("cdr", 13);
rude.send(call);
// Then, as a good client would: /joint_states.
setTimeout(() => rude.send(JSON.stringify({ op: "subscribe", subscriptions: [{ id: 7, channelId: joint.id }] })), 300);

for (let i = 0; i < extra; i++) {
  const entry = { connected: false, status: null, body: null };
  result.extra.push(entry);
  const ws = new WebSocket(url, PROTOCOLS);
  ws.on("open", () => (entry.connected = true));
  ws.on("unexpected-response", (_req, res) => {
    entry.status = res.statusCode;
    let body = "";
    res.on("data", (d) => (body += d));
    res.on("end", () => (entry.body = body));
  });
  ws.on("error", () => {});
  setTimeout(() => ws.terminate(), seconds * 1000 - 100);
}

setTimeout(() => {
  result.rude.open = rude.readyState === WebSocket.OPEN;
  result.rude.rate_hz = firstAt && lastAt > firstAt ? (result.rude.count - 1) / ((lastAt - firstAt) / 1000) : 0;
  result.stalled.open = stalled.readyState === WebSocket.OPEN;
  console.log(JSON.stringify(result));
  process.exit(0);
}, seconds * 1000);
