// Recorded messages judged by Foxglove's published schemas, for the tests of the dive files:
// each line of standard input {"schemaName", "schema": hex FileDescriptorSet, "data": hex bytes}
// gives one line of output, the JSON list of its problems ([] when valid).
import { createInterface } from "node:readline";
import { decoder, problems } from "./validate.mjs";

const decoders = new Map();
for await (const line of createInterface({ input: process.stdin })) {
  if (!line.trim()) continue;
  const { schemaName, schema, data } = JSON.parse(line);
  const key = `${schemaName}:${schema}`;
  if (!decoders.has(key)) decoders.set(key, decoder(schemaName, Buffer.from(schema, "hex")));
  const msg = decoders.get(key)(Buffer.from(data, "hex"));
  process.stdout.write(JSON.stringify(problems(schemaName, msg)) + "\n");
}
