// A test client of rodr-view built from the packages Foxglove publishes: @foxglove/ws-protocol
// speaks the protocol, @foxglove/rosmsg parses each channel's ros2msg schema and
// @foxglove/rosmsg2-serialization decodes its CDR messages. It prints one JSON line per event on
// stdout (what the tests read) and a summary at the end.
//
// node client.mjs --url ws://127.0.0.1:8765 [--dump T1,T2] [--play SPEED] [--seek-after N:NS]
//   [--get-params] [--set-after N:NAME=JSON ...] [--until-ended] [--seconds S]
//   [--stop-after-count TOPIC:N] [--until-quiet S]
//
// --until-quiet S ends the client once S seconds pass without a message on any channel but the
// view's own /rodr_view/stats, after the first.
//
// The SDK's playback control (its PlaybackControlRequest and PlaybackState binary messages) is not
// in @foxglove/ws-protocol 0.8.0; this client writes and reads those two frames itself, after the
// SDK's source (foxglove-sdk, protocol v1 client opcode 3, server opcode 5).
import WebSocket from "ws";
import wsProtocol from "@foxglove/ws-protocol";
import rosmsg from "@foxglove/rosmsg";
import rosmsg2 from "@foxglove/rosmsg2-serialization";

const { FoxgloveClient } = wsProtocol;
const { parse } = rosmsg;
const { MessageReader } = rosmsg2;

function args(argv) {
  const a = { dump: [], set: [], seconds: 30, getParams: false, untilEnded: false };
  for (let i = 2; i < argv.length; i++) {
    const k = argv[i];
    const v = () => argv[++i];
    if (k === "--url") a.url = v();
    else if (k === "--dump") a.dump = v().split(",").filter((x) => x);
    else if (k === "--play") a.play = Number(v());
    else if (k === "--seek-after") a.seekAfter = v();
    else if (k === "--get-params") a.getParams = true;
    else if (k === "--set-after") a.set.push(v());
    else if (k === "--until-ended") a.untilEnded = true;
    else if (k === "--seconds") a.seconds = Number(v());
    else if (k === "--stop-after-count") a.stopAfter = v();
    else if (k === "--until-quiet") a.untilQuiet = Number(v());
    else throw new Error(`unknown argument ${k}`);
  }
  if (!a.url) throw new Error("--url is required");
  return a;
}

const opt = args(process.argv);
const out = (o) =>
  process.stdout.write(
    JSON.stringify(o, (_k, v) =>
      typeof v === "bigint" ? v.toString() : ArrayBuffer.isView(v) ? Array.from(v) : v,
    ) + "\n",
  );

const ws = new WebSocket(opt.url, ["foxglove.sdk.v1"]);
const client = new FoxgloveClient({ ws });
const channels = new Map(); // id -> {topic, encoding, schemaName, decode}
const bySub = new Map(); // subscription id -> channel id
const counts = {};
let decodeErrors = 0;
let received = 0;
let requestNo = 0;
let ended = false;
const pendingSets = [...opt.set];
const textDecoder = new TextDecoder();

function decoderFor(ch) {
  if (ch.encoding === "cdr" && ch.schemaEncoding === "ros2msg") {
    const reader = new MessageReader(parse(ch.schema, { ros2: true }));
    return (data) => reader.readMessage(data);
  }
  if (ch.encoding === "json") return (data) => JSON.parse(textDecoder.decode(data));
  return null;
}

function playback(command, speed, seekNs) {
  const id = `r${requestNo++}`;
  const idBytes = new TextEncoder().encode(id);
  const buf = Buffer.alloc(1 + 1 + 4 + 1 + 8 + 4 + idBytes.length);
  let o = 0;
  buf.writeUInt8(3, o++); // PlaybackControlRequest
  buf.writeUInt8(command === "play" ? 0 : 1, o++);
  buf.writeFloatLE(speed, o);
  o += 4;
  buf.writeUInt8(seekNs === undefined ? 0 : 1, o++);
  buf.writeBigUInt64LE(seekNs === undefined ? 0n : BigInt(seekNs), o);
  o += 8;
  buf.writeUInt32LE(idBytes.length, o);
  o += 4;
  Buffer.from(idBytes).copy(buf, o);
  ws.send(buf);
  out({ ev: "playback_request", id, command, speed, seek_ns: seekNs });
}

function parsePlaybackState(data) {
  const b = Buffer.from(data);
  if (b.length < 19 || b.readUInt8(0) !== 5) return null;
  const len = b.readUInt32LE(15);
  return {
    status: ["playing", "paused", "buffering", "ended"][b.readUInt8(1)] ?? "unknown",
    current_ns: b.readBigUInt64LE(2).toString(),
    speed: b.readFloatLE(10),
    did_seek: b.readUInt8(14) === 1,
    request_id: len ? b.subarray(19, 19 + len).toString() : null,
  };
}

ws.addEventListener("message", (event) => {
  if (!(event.data instanceof ArrayBuffer)) return;
  const s = parsePlaybackState(event.data);
  if (s) {
    out({ ev: "playback_state", ...s });
    if (s.status === "ended") {
      ended = true;
      if (opt.untilEnded) finish();
    }
  }
});

client.on("error", (e) => {
  // The playback state frame is read above; ws-protocol 0.8.0 does not know its opcode.
  if (!String(e?.message ?? e).includes("Unrecognized server opcode in binary message: 5"))
    out({ ev: "error", error: String(e?.message ?? e) });
});
client.on("serverInfo", (info) => out({ ev: "server_info", name: info.name, capabilities: info.capabilities }));
client.on("status", (s) => out({ ev: "status", level: s.level, message: s.message }));
client.on("parameterValues", (p) => out({ ev: "parameters", id: p.id ?? null, parameters: p.parameters }));
client.on("time", (t) => out({ ev: "time", ns: t.timestamp.toString() }));
client.on("advertise", (chs) => {
  for (const ch of chs) {
    let decode = null;
    try {
      decode = decoderFor(ch);
    } catch (e) {
      out({ ev: "error", error: `schema of ${ch.topic}: ${e}` });
    }
    channels.set(ch.id, { topic: ch.topic, decode });
    counts[ch.topic] = 0;
    bySub.set(client.subscribe(ch.id), ch.id);
    out({ ev: "advertise", topic: ch.topic, encoding: ch.encoding, schema_name: ch.schemaName, schema_encoding: ch.schemaEncoding });
  }
  if (opt.getParams) client.getParameters([], "get-all");
  if (opt.play !== undefined) setTimeout(() => playback("play", opt.play), 200);
});
client.on("message", ({ subscriptionId, timestamp, data }) => {
  const ch = channels.get(bySub.get(subscriptionId));
  if (!ch) return;
  counts[ch.topic] += 1;
  received += 1;
  if (ch.topic !== "/rodr_view/stats") lastActivity = Date.now();
  let msg = null;
  if (ch.decode) {
    try {
      msg = ch.decode(new Uint8Array(data.buffer, data.byteOffset, data.byteLength));
    } catch (e) {
      decodeErrors += 1;
      out({ ev: "decode_error", topic: ch.topic, error: String(e) });
    }
  }
  if (opt.dump.includes(ch.topic) || opt.dump.includes("*")) {
    // The wall clock at receipt, µs (sub-millisecond: the time origin plus the monotonic clock).
    const recvUs = Math.round((performance.timeOrigin + performance.now()) * 1000);
    out({ ev: "msg", topic: ch.topic, t: timestamp, recv_us: recvUs, msg });
  }
  while (pendingSets.length) {
    const [n, rest] = pendingSets[0].split(/:(.*)/s);
    if (received < Number(n)) break;
    pendingSets.shift();
    const [name, value] = rest.split(/=(.*)/s);
    client.setParameters([{ name, value: JSON.parse(value) }], `set-${name}`);
    out({ ev: "set_request", name, value: JSON.parse(value) });
  }
  if (opt.seekAfter) {
    const [n, ns] = opt.seekAfter.split(":");
    if (received >= Number(n)) {
      opt.seekAfter = undefined;
      playback("play", opt.play ?? 1, ns);
    }
  }
  if (opt.stopAfter) {
    const [topic, n] = opt.stopAfter.split(/:(?=[^:]*$)/);
    if ((counts[topic] ?? 0) >= Number(n)) finish();
  }
});

let lastActivity = null;
if (opt.untilQuiet !== undefined) {
  setInterval(() => {
    if (lastActivity !== null && Date.now() - lastActivity >= opt.untilQuiet * 1000) finish();
  }, 100);
}

let finished = false;
function finish() {
  if (finished) return;
  finished = true;
  out({ ev: "summary", counts, decode_errors: decodeErrors, ended });
  ws.close();
  setTimeout(() => process.exit(0), 100);
}
ws.on("close", () => {
  if (!finished) {
    out({ ev: "closed" });
    finish();
  }
});
setTimeout(finish, opt.seconds * 1000);
