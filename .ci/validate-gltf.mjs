// Runs the Khronos glTF-Validator (npm gltf-validator, installed by .ci/setup into .ci/node) on one
// file and prints its counts and the first messages as JSON. Used by tests/gltf_out.rs.
import fs from 'fs';
import path from 'path';
import { createRequire } from 'module';
const require = createRequire(path.join(path.dirname(new URL(import.meta.url).pathname), 'node', 'package.json'));
const validator = require('gltf-validator');
const f = process.argv[2];
const report = await validator.validateBytes(new Uint8Array(fs.readFileSync(f)), {
  uri: path.basename(f),
  externalResourceFunction: (uri) => new Promise((resolve, reject) => {
    try { resolve(new Uint8Array(fs.readFileSync(path.join(path.dirname(f), decodeURIComponent(uri))))); }
    catch (e) { reject(e.toString()); }
  }),
});
const i = report.issues;
console.log(JSON.stringify({ errors: i.numErrors, warnings: i.numWarnings, infos: i.numInfos, messages: i.messages.slice(0, 10) }));
