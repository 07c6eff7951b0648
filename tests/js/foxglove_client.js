// An independent Foxglove client for tests/foxglove_live.rs: @foxglove/ws-protocol's
// FoxgloveClient (over the `ws` package, subprotocol foxglove.sdk.v1) subscribes to every
// channel the server advertises, decodes each message with protobufjs from the schema the
// server sent (a FileDescriptorSet), checks it against @foxglove/schemas' JSON schema of the
// same name, and prints one JSON line per message (images: format and size only). It exits 0
// once it has printed SCENES SceneUpdates with entities and at least one message of every other
// expected schema, 1 on error or after TIMEOUT_S.
//
//   node tests/js/foxglove_client.js ws://127.0.0.1:8765 SCENES TIMEOUT_S
"use strict";

const { FoxgloveClient } = require("@foxglove/ws-protocol");
const schemas = require("@foxglove/schemas/jsonschema");
const protobuf = require("protobufjs");
const descriptor = require("protobufjs/ext/descriptor");
const WebSocket = require("ws");

const [url, scenesArg, timeoutArg] = process.argv.slice(2);
const wantScenes = Number(scenesArg || 5);
const EXPECTED = [
  "foxglove.SceneUpdate",
  "foxglove.CompressedImage",
  "foxglove.ImageAnnotations",
  "foxglove.CameraCalibration",
  "foxglove.FrameTransform",
];

const fail = (msg) => {
  console.error("foxglove_client: " + msg);
  process.exit(1);
};
setTimeout(() => fail(`timed out; seen ${JSON.stringify(seen)}`), 1000 * Number(timeoutArg || 20));

const ws = new WebSocket(url, ["foxglove.sdk.v1"]);
const client = new FoxgloveClient({ ws });
const channels = new Map(); // subscription id -> { topic, schemaName, type }
const seen = {};
let scenes = 0;

// Every field of a decoded message is one its JSON schema (from @foxglove/schemas) defines.
// Times and durations are exempt: on protobuf they are google.protobuf.Timestamp / Duration
// (seconds, nanos), in the JSON schemas {sec, nsec}.
function checkAgainstSchema(obj, schema, path) {
  if (schema.title === "time" || schema.title === "duration") return;
  if (schema.type !== "object" || obj === null || typeof obj !== "object") return;
  for (const [k, v] of Object.entries(obj)) {
    // protobufjs names fields in camelCase, the schemas in snake_case.
    const prop = schema.properties[k] || schema.properties[k.replace(/[A-Z]/g, (c) => "_" + c.toLowerCase())];
    if (!prop) fail(`${path}.${k}: not a field of ${schema.title}`);
    if (prop.type === "array" && Array.isArray(v) && prop.items) {
      v.forEach((item, i) => checkAgainstSchema(item, prop.items, `${path}.${k}[${i}]`));
    } else if (prop.type === "object") {
      checkAgainstSchema(v, prop, `${path}.${k}`);
    }
  }
}

client.on("error", (e) => fail(String(e && e.message ? e.message : e)));
client.on("serverInfo", (info) => console.log(JSON.stringify({ serverInfo: info.name })));
client.on("advertise", (list) => {
  for (const ch of list) {
    if (ch.encoding !== "protobuf" || ch.schemaEncoding !== "protobuf") {
      fail(`${ch.topic}: encoding ${ch.encoding}/${ch.schemaEncoding}, expected protobuf`);
    }
    const jsonName = ch.schemaName.replace(/^foxglove\./, "");
    if (!schemas[jsonName] || schemas[jsonName].title !== ch.schemaName) {
      fail(`${ch.topic}: ${ch.schemaName} is not a Foxglove schema`);
    }
    const fds = descriptor.FileDescriptorSet.decode(Buffer.from(ch.schema, "base64"));
    const type = protobuf.Root.fromDescriptor(fds).lookupType(ch.schemaName);
    const id = client.subscribe(ch.id);
    channels.set(id, { topic: ch.topic, schemaName: ch.schemaName, type, json: schemas[jsonName] });
    console.log(JSON.stringify({ advertised: ch.topic, schema: ch.schemaName }));
  }
});
client.on("message", ({ subscriptionId, timestamp, data }) => {
  const ch = channels.get(subscriptionId);
  if (!ch) return;
  const decoded = ch.type.decode(new Uint8Array(data.buffer, data.byteOffset, data.byteLength));
  const obj = ch.type.toObject(decoded, { longs: Number, bytes: Array, defaults: false });
  if (ch.schemaName === "foxglove.CompressedImage") {
    const bytes = obj.data || [];
    obj.data = { length: bytes.length, jpeg: bytes[0] === 0xff && bytes[1] === 0xd8 };
  }
  checkAgainstSchema(obj, ch.json, ch.schemaName);
  seen[ch.schemaName] = (seen[ch.schemaName] || 0) + 1;
  console.log(JSON.stringify({ topic: ch.topic, schema: ch.schemaName, log_time_ns: Number(timestamp), message: obj }));
  if (ch.schemaName === "foxglove.SceneUpdate" && (obj.entities || []).length > 0) scenes++;
  if (scenes >= wantScenes && EXPECTED.every((s) => seen[s])) {
    ws.close();
    process.exit(0);
  }
});
