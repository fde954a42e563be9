// @ts-check
// The generated declarations in types/ are what openapi-typescript makes of the committed schema
// files (tests/test_web_types.py checks those files against the station itself): a schema file
// changed without `npm run types` fails here.

import { test } from "node:test";
import assert from "node:assert/strict";
import { execFileSync } from "node:child_process";
import { fileURLToPath } from "node:url";

const WEB = fileURLToPath(new URL("..", import.meta.url));
const CLI = fileURLToPath(new URL("../node_modules/openapi-typescript/bin/cli.js", import.meta.url));

/** The pairs `npm run types` generates (package.json), with its options. */
const GENERATED = [["types/openapi.json", "types/api.d.ts"], ["types/telemetry.json", "types/telemetry.d.ts"]];

for (const [schema, out] of GENERATED) {
  test(`${out} is generated from ${schema}`, () => {
    try {
      execFileSync(process.execPath, [CLI, schema, "-o", out, "--default-non-nullable", "false", "--check"],
        { cwd: WEB, stdio: "pipe" });
    } catch (e) {
      const err = /** @type {{stdout?: Buffer, stderr?: Buffer}} */ (e);
      assert.fail(`${out} is not what ${schema} generates: run \`npm run types\` in web/\n${err.stdout ?? ""}${err.stderr ?? ""}`);
    }
  });
}
