// Write an MCAP file with Foxglove's own writers (@mcap/core), for the reader tests:
//   node write_mcap.js writer OUT '{"useChunks":true,...,"compression":"zstd"}'
//     McapWriter with those options (every McapWriterOptions flag, chunkSize, compression
//     "" or "zstd");
//   node write_mcap.js builder OUT '{"padRecords":true,"summary":true}'
//     McapRecordBuilder record by record: records padded past their known fields, with or
//     without a summary section.
//   node write_mcap.js matrix DIR
//     every valid combination of the two (McapWriter's flags, chunk size and compression;
//     the builder's padding and summary), one file each, named by its options; prints the
//     names.
// The content is fixed: a schema'd channel and a schemaless one, 300 messages, two
// attachments and two metadata records.
const fs = require("fs");
const { McapWriter, McapRecordBuilder, McapConstants } = require("@mcap/core");
const zstd = require("@foxglove/wasm-zstd");

const encoder = new TextEncoder();
const SCHEMA = { name: "lab/Sample", encoding: "ros2msg", data: encoder.encode("float64 x\nstring s\n") };
const MESSAGES = 300;

function content(i) {
  return encoder.encode(JSON.stringify({ i, x: i * 0.5 }));
}

async function viaWriter(out, options) {
  await zstd.isLoaded;
  const chunks = [];
  let position = 0n;
  const writable = {
    write: async (buffer) => { chunks.push(Buffer.from(buffer)); position += BigInt(buffer.byteLength); },
    position: () => position,
  };
  const { compression, ...flags } = options;
  const writer = new McapWriter({
    writable, ...flags,
    compressChunk: compression === "zstd"
      ? (data) => ({ compression: "zstd", compressedData: zstd.compress(data) })
      : undefined,
  });
  await writer.start({ profile: "", library: "write_mcap.js" });
  const schemaId = await writer.registerSchema(SCHEMA);
  const typed = await writer.registerChannel({ topic: "/typed", schemaId, messageEncoding: "cdr", metadata: new Map([["k", "v"]]) });
  const bare = await writer.registerChannel({ topic: "/schemaless", schemaId: 0, messageEncoding: "json", metadata: new Map() });
  for (let i = 0; i < MESSAGES; i++) {
    await writer.addMessage({ channelId: i % 3 ? typed : bare, sequence: i, logTime: BigInt(1000 + i * 1000), publishTime: BigInt(i * 1000), data: content(i) });
    if (i === 100) await writer.addAttachment({ name: "calibration.yaml", mediaType: "text/yaml", logTime: 5n, createTime: 6n, data: encoder.encode("gain: 2\n") });
    if (i === 200) await writer.addMetadata({ name: "run", metadata: new Map([["who", "foxglove"]]) });
  }
  await writer.addAttachment({ name: "empty", mediaType: "application/octet-stream", logTime: 7n, createTime: 8n, data: new Uint8Array() });
  await writer.addMetadata({ name: "empty", metadata: new Map() });
  await writer.end();
  fs.writeFileSync(out, Buffer.concat(chunks));
}

function viaBuilder(out, options) {
  const b = new McapRecordBuilder({ padRecords: options.padRecords });
  b.writeMagic();
  b.writeHeader({ profile: "", library: "write_mcap.js builder" });
  const schema = { id: 1, ...SCHEMA };
  const typed = { id: 1, schemaId: 1, topic: "/typed", messageEncoding: "cdr", metadata: new Map([["k", "v"]]) };
  const bare = { id: 2, schemaId: 0, topic: "/schemaless", messageEncoding: "json", metadata: new Map() };
  b.writeSchema(schema);
  b.writeChannel(typed);
  b.writeChannel(bare);
  const counts = new Map([[1, 0n], [2, 0n]]);
  for (let i = 0; i < MESSAGES; i++) {
    const channelId = i % 3 ? 1 : 2;
    counts.set(channelId, counts.get(channelId) + 1n);
    b.writeMessage({ channelId, sequence: i, logTime: BigInt(1000 + i * 1000), publishTime: BigInt(i * 1000), data: content(i) });
    if (i === 100) b.writeAttachment({ name: "calibration.yaml", mediaType: "text/yaml", logTime: 5n, createTime: 6n, data: encoder.encode("gain: 2\n") });
    if (i === 200) b.writeMetadata({ name: "run", metadata: new Map([["who", "foxglove"]]) });
  }
  b.writeAttachment({ name: "empty", mediaType: "application/octet-stream", logTime: 7n, createTime: 8n, data: new Uint8Array() });
  b.writeMetadata({ name: "empty", metadata: new Map() });
  b.writeDataEnd({ dataSectionCrc: 0 });
  let summaryStart = 0n;
  if (options.summary) {
    summaryStart = BigInt(b.length);
    b.writeSchema(schema);
    b.writeChannel(typed);
    b.writeChannel(bare);
    b.writeStatistics({ messageCount: BigInt(MESSAGES), schemaCount: 1, channelCount: 2, attachmentCount: 2, metadataCount: 2, chunkCount: 0, messageStartTime: 1000n, messageEndTime: BigInt(1000 + (MESSAGES - 1) * 1000), channelMessageCounts: counts });
  }
  b.writeFooter({ summaryStart, summaryOffsetStart: 0n, summaryCrc: 0 });
  b.writeMagic();
  fs.writeFileSync(out, b.buffer);
}

const CHUNK_FLAGS = ["useMessageIndex", "useChunkIndex"];
const FLAGS = ["useStatistics", "useSummaryOffsets", "repeatSchemas", "repeatChannels",
  "useAttachmentIndex", "useMetadataIndex"];

function* combinations(names) {
  for (let bits = 0; bits < 2 ** names.length; bits++) {
    yield Object.fromEntries(names.map((name, k) => [name, Boolean(bits & (1 << k))]));
  }
}

async function matrix(dir) {
  const made = [];
  for (const flags of combinations(FLAGS)) {
    const variants = [{ useChunks: false }];
    for (const chunked of combinations(CHUNK_FLAGS)) {
      for (const compression of ["", "zstd"]) {
        for (const chunkSize of [400, 1024 * 1024]) {
          variants.push({ useChunks: true, ...chunked, compression, chunkSize });
        }
      }
    }
    for (const variant of variants) {
      const options = { ...flags, ...variant };
      const name = "writer-" + Object.entries(options).map(([k, v]) => `${k}=${v}`).join(",") + ".mcap";
      await viaWriter(`${dir}/${name}`, options);
      made.push(name);
    }
  }
  for (const padRecords of [false, true]) {
    for (const summary of [false, true]) {
      const name = `builder-padRecords=${padRecords},summary=${summary}.mcap`;
      viaBuilder(`${dir}/${name}`, { padRecords, summary });
      made.push(name);
    }
  }
  console.log(JSON.stringify(made));
}

const [mode, out, json] = process.argv.slice(2);
const options = JSON.parse(json || "{}");
const run = { writer: () => viaWriter(out, options), builder: async () => viaBuilder(out, options),
  matrix: () => matrix(out) }[mode];
run().catch((e) => { console.error("ERROR " + e.message); process.exit(1); });
