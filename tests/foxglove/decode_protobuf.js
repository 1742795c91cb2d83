// Decode protobuf messages as the Foxglove app does: the type from the schema's
// FileDescriptorSet (protobufjs). stdin: one JSON object {schemaName, schema (base64),
// messages: [base64, ...]}; stdout: the decoded messages as one JSON list.
const protobuf = require("protobufjs");
const descriptor = require("protobufjs/ext/descriptor");

let input = "";
process.stdin.on("data", (chunk) => { input += chunk; });
process.stdin.on("end", () => {
  const { schemaName, schema, messages } = JSON.parse(input);
  const set = descriptor.FileDescriptorSet.decode(Buffer.from(schema, "base64"));
  const type = protobuf.Root.fromDescriptor(set).lookupType(schemaName);
  const decoded = messages.map((m) => type.toObject(type.decode(Buffer.from(m, "base64")),
                                                    { longs: Number, defaults: true }));
  console.log(JSON.stringify(decoded));
});
