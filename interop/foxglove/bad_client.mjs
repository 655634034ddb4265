// Clients of rodr-view that misbehave, for its robustness test.
//   node bad_client.mjs URL stall     subscribes to every channel, then never reads again
//   node bad_client.mjs URL garbage   sends malformed text, unknown binary opcodes, a huge frame,
//                                     reconnecting whenever the server closes the connection
import WebSocket from "ws";

const [url, how] = process.argv.slice(2);

function stall() {
  const ws = new WebSocket(url, ["foxglove.sdk.v1"]);
  ws.on("message", (data, isBinary) => {
    if (isBinary) return;
    const m = JSON.parse(data.toString());
    if (m.op !== "advertise") return;
    const subscriptions = m.channels.map((c, i) => ({ id: 1000 + c.id + i, channelId: c.id }));
    ws.send(JSON.stringify({ op: "subscribe", subscriptions }));
    console.log(`subscribed to ${subscriptions.length} channels; reading no more`);
    // Stop reading from the socket: the server's queue for this client fills.
    setTimeout(() => ws._socket.pause(), 100);
  });
  ws.on("error", (e) => console.log(`stall: ${e.message}`));
}

let connections = 0;
function garbage() {
  let sent = 0;
  connections += 1;
  const ws = new WebSocket(url, ["foxglove.sdk.v1"], { maxPayload: 0 });
  ws.on("open", () => {
    const huge = Buffer.alloc(32 * 1024 * 1024, 0xab);
    const tick = setInterval(() => {
      if (ws.readyState !== WebSocket.OPEN) return clearInterval(tick);
      ws.send("{not json");
      ws.send(JSON.stringify({ op: "subscribe", subscriptions: "x" }));
      ws.send(JSON.stringify({ op: "setParameters", parameters: [{ name: 7 }] }));
      ws.send(Buffer.from([0x7f, 1, 2, 3]));
      ws.send(Buffer.from([0x03]));
      if (sent++ % 50 === 49) ws.send(huge);
      if (sent % 25 === 0) console.log(`connection ${connections}: ${sent} rounds of garbage sent`);
    }, 10);
  });
  ws.on("close", (code) => {
    console.log(`connection ${connections} closed by the server (${code}) after ${sent} rounds`);
    setTimeout(garbage, 200);
  });
  ws.on("error", () => {});
}

if (how === "stall") stall();
else if (how === "garbage") garbage();
else throw new Error(`unknown mode ${how}`);
