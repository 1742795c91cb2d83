// Watch a live view as the Foxglove app does: Foxglove's own client (@foxglove/ws-protocol)
// over `ws`, ros2msg channels decoded with @foxglove/rosmsg + rosmsg2-serialization, protobuf
// channels (the SDK's SceneUpdate) with protobufjs from the schema's FileDescriptorSet, JSON
// channels as JSON.
//
//   node live_client.js URL SUBPROTOCOL SECONDS [PUBLISH_TOPIC]
//
// Prints one JSON line: the subprotocol the server accepted, the channels advertised (topic,
// encoding, schema name and encoding), messages decoded per topic, the pairs (stamp, state q3,
// scene cart x) for stamps seen on both /joint_states and /scene, the first tracking error,
// and any error. With PUBLISH_TOPIC it also advertises a JointState channel there and sends
// ten messages (a client trying to drive the graph).
const WebSocket = require("ws");
const { FoxgloveClient } = require("@foxglove/ws-protocol");
const { parse } = require("@foxglove/rosmsg");
const { MessageReader, MessageWriter } = require("@foxglove/rosmsg2-serialization");
const protobuf = require("protobufjs");
const descriptor = require("protobufjs/ext/descriptor");

const [url, subprotocol, seconds, publishTopic] = process.argv.slice(2);
const WATCH = ["/joint_states", "/scene", "/derived/tracking_error", "/derived/drive"];

function decoderFor(channel) {
  if (channel.encoding === "cdr" && channel.schemaEncoding === "ros2msg") {
    const reader = new MessageReader(parse(channel.schema, { ros2: true }));
    return (bytes) => reader.readMessage(bytes);
  }
  if (channel.encoding === "protobuf") {
    const set = descriptor.FileDescriptorSet.decode(Buffer.from(channel.schema, "base64"));
    const type = protobuf.Root.fromDescriptor(set).lookupType(channel.schemaName);
    return (bytes) => type.toObject(type.decode(bytes), { longs: Number, defaults: true });
  }
  if (channel.encoding === "json") {
    return (bytes) => JSON.parse(new TextDecoder().decode(bytes));
  }
  return null;
}

const out = { subprotocol: null, channels: [], counts: {}, pairs: [], error: null,
              firstError: null, published: 0 };
const states = new Map();
const scenes = new Map();
const ws = new WebSocket(url, [subprotocol]);
const client = new FoxgloveClient({ ws });
const bySubscription = new Map();

client.on("open", () => { out.subprotocol = ws.protocol; });
client.on("error", (err) => { out.error = String(err && err.message ? err.message : err); });
client.on("advertise", (channels) => {
  for (const channel of channels) {
    out.channels.push({ topic: channel.topic, encoding: channel.encoding,
                        schemaName: channel.schemaName, schemaEncoding: channel.schemaEncoding });
    if (WATCH.includes(channel.topic)) {
      const decode = decoderFor(channel);
      bySubscription.set(client.subscribe(channel.id), [channel.topic, decode]);
    }
  }
});
client.on("message", ({ subscriptionId, data }) => {
  const [topic, decode] = bySubscription.get(subscriptionId);
  const bytes = new Uint8Array(data.buffer, data.byteOffset, data.byteLength);
  const message = decode(bytes);
  out.counts[topic] = (out.counts[topic] || 0) + 1;
  if (topic === "/joint_states") {
    const stamp = BigInt(message.header.stamp.sec) * 1000000000n +
      BigInt(message.header.stamp.nanosec);
    states.set(stamp, message.position[2]);
  } else if (topic === "/scene") {
    const entity = message.entities.find((e) => e.id === "pendulum");
    const stamp = BigInt(entity.timestamp.seconds) * 1000000000n + BigInt(entity.timestamp.nanos);
    scenes.set(stamp, entity.cubes[0].pose.position.x);
  } else if (topic === "/derived/tracking_error" && out.firstError === null) {
    out.firstError = message;
  }
});

if (publishTopic) {
  client.on("serverInfo", () => {
    const schema = "std_msgs/Header header\nstring[] name\nfloat64[] position\n" +
      "float64[] velocity\nfloat64[] effort\n================================================" +
      "================================\nMSG: std_msgs/Header\nbuiltin_interfaces/Time " +
      "stamp\nstring frame_id\n================================================" +
      "================================\nMSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n";
    const writer = new MessageWriter(parse(schema, { ros2: true }));
    const id = client.advertise({ topic: publishTopic, encoding: "cdr",
                                  schemaName: "sensor_msgs/msg/JointState",
                                  schema, schemaEncoding: "ros2msg" });
    let sent = 0;
    let timer = null;
    // first after 1 s: the server makes the graph's publisher within 0.1 s of the advertise,
    // and the graph's readers match it within the next few hundred ms
    setTimeout(() => { timer = setInterval(send, 100); }, 1000);
    const send = () => {
      const bytes = writer.writeMessage({ header: { stamp: { sec: 0, nanosec: 0 },
                                                    frame_id: "" },
                                          name: ["pendulum_1", "pendulum_2", "cart"],
                                          position: [], velocity: [], effort: [1, 2, 3] });
      try {
        client.sendMessage(id, bytes);
        out.published += 1;
      } catch (err) {
        out.error = String(err.message || err);
      }
      if (++sent >= 10) clearInterval(timer);
    };
  });
}

setTimeout(() => {
  for (const [stamp, x] of scenes) {
    if (states.has(stamp)) out.pairs.push([Number(stamp), states.get(stamp), x]);
  }
  console.log(JSON.stringify(out));
  ws.close();
  process.exit(0);
}, Number(seconds) * 1000);
