// Foxglove's published schemas (@foxglove/schemas, JSON Schema form) as the judge of the
// station's scene messages, live (client.mjs) and recorded (validate_file.mjs).
//
// The station sends the well-known types protobuf-encoded, each channel carrying its
// FileDescriptorSet. A message is decoded with protobufjs from that descriptor and turned into
// the JSON form the schemas describe: google.protobuf.Timestamp and Duration {seconds, nanos}
// become {sec, nsec}, enums their numbers, field names snake_case, every field present (an
// unset message field is null, which the schemas refuse).
import { createRequire } from "node:module";
import Ajv from "ajv";
import protobuf from "protobufjs";
import descriptor from "protobufjs/ext/descriptor/index.js";

const require = createRequire(import.meta.url);
const schemas = require("@foxglove/schemas/jsonschema");

const ajv = new Ajv({ strict: false, allErrors: true });

/** A decoder for messages of `name` (e.g. "foxglove.SceneUpdate") from a descriptor set. */
export function decoder(name, descriptorBytes) {
  const set = descriptor.FileDescriptorSet.decode(descriptorBytes);
  const root = protobuf.Root.fromDescriptor(set);
  const type = root.lookupType(name);
  return (bytes) => toSchemaForm(type.toObject(type.decode(bytes), { longs: Number, enums: Number, defaults: true, arrays: true }));
}

function toSchemaForm(v) {
  if (Array.isArray(v)) return v.map(toSchemaForm);
  if (v && typeof v === "object") {
    const keys = Object.keys(v);
    if (keys.length === 2 && keys.includes("seconds") && keys.includes("nanos")) {
      return { sec: Number(v.seconds), nsec: Number(v.nanos) };
    }
    // protobufjs names fields in camelCase; the schemas keep the .proto's snake_case
    return Object.fromEntries(keys.map((k) => [k.replace(/[A-Z]/g, (c) => `_${c.toLowerCase()}`), toSchemaForm(v[k])]));
  }
  return v;
}

/** The schema errors of `message` against Foxglove's schema of `name` ([] when valid). */
export function problems(name, message) {
  const short = name.replace(/^foxglove\./, "");
  const schema = schemas[short];
  if (!schema) return [`no published schema named ${name}`];
  const check = ajv.getSchema(name) ?? (ajv.addSchema(schema, name), ajv.getSchema(name));
  return check(message) ? [] : check.errors.map((e) => `${e.instancePath} ${e.message}`);
}
