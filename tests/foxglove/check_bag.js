// Read an MCAP file as the Foxglove app does: its indexed reader, the ros2msg schema parser
// (@foxglove/rosmsg) and the CDR deserializer (@foxglove/rosmsg2-serialization).
// Prints one JSON line: schemas parsed, messages decoded per topic, and the first
// /joint_states message's position, so that a test can compare it with the bag.
const fs = require("fs");
const { parse } = require("@foxglove/rosmsg");
const { MessageReader } = require("@foxglove/rosmsg2-serialization");
const { McapIndexedReader } = require("@mcap/core");
const zstd = require("@foxglove/wasm-zstd");

async function main() {
  await zstd.isLoaded;
  const buf = fs.readFileSync(process.argv[2]);
  const readable = {
    size: async () => BigInt(buf.length),
    read: async (offset, length) => buf.subarray(Number(offset), Number(offset + length)),
  };
  const reader = await McapIndexedReader.Initialize({
    readable,
    decompressHandlers: { zstd: (data, size) => zstd.decompress(data, Number(size)) },
  });
  const readers = new Map();
  for (const channel of reader.channelsById.values()) {
    const schema = reader.schemasById.get(channel.schemaId);
    const definitions = parse(new TextDecoder().decode(schema.data), { ros2: true });
    readers.set(channel.id, [channel.topic, new MessageReader(definitions)]);
  }
  const counts = {};
  let firstPosition = null;
  for await (const message of reader.readMessages()) {
    const [topic, messageReader] = readers.get(message.channelId);
    const decoded = messageReader.readMessage(message.data);
    counts[topic] = (counts[topic] || 0) + 1;
    if (topic === "/joint_states" && firstPosition === null) {
      firstPosition = Array.from(decoded.position);
    }
  }
  console.log(JSON.stringify({ schemas: reader.schemasById.size, counts, firstPosition }));
}
main().catch((e) => { console.error("ERROR " + e.message); process.exit(1); });
