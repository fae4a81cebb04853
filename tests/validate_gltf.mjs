// Run the Khronos glTF-Validator (npm gltf-validator) on files and print one JSON report
// per line: node validate_gltf.mjs NODE_MODULES_DIR FILE...
// External resources are read from each file's folder (relative URIs only).
import { createRequire } from "module";
import fs from "fs";
import path from "path";

const [modulesDir, ...files] = process.argv.slice(2);
const require = createRequire(path.join(path.resolve(modulesDir), "noop.js"));
const validator = require("gltf-validator");

for (const file of files) {
  const full = path.resolve(file);
  const report = await validator.validateBytes(new Uint8Array(fs.readFileSync(full)), {
    uri: path.basename(full),
    maxIssues: 0,
    writeTimestamp: false,
    externalResourceFunction: (uri) =>
      new Promise((resolve, reject) => {
        fs.readFile(path.resolve(path.dirname(full), decodeURIComponent(uri)), (err, data) =>
          err ? reject(err.toString()) : resolve(new Uint8Array(data)));
      }),
  });
  console.log(JSON.stringify(report));
}
