// Runs the Khronos glTF-Validator (npm package `gltf-validator`, found through NODE_PATH) on one
// .glb/.gltf file; external resources load relative to it. Prints the issue counts and the first
// messages as one JSON line; exits 1 when the report has errors.
// Usage: NODE_PATH=.../node_modules node tests/gltf_validate.js FILE
const fs = require('fs');
const path = require('path');
const validator = require('gltf-validator');
const file = process.argv[2];
const dir = path.dirname(file);
validator
  .validateBytes(new Uint8Array(fs.readFileSync(file)), {
    uri: file,
    maxIssues: 100,
    externalResourceFunction: (uri) =>
      Promise.resolve(new Uint8Array(fs.readFileSync(path.join(dir, decodeURIComponent(uri))))),
  })
  .then((report) => {
    const i = report.issues;
    console.log(JSON.stringify({
      errors: i.numErrors, warnings: i.numWarnings, infos: i.numInfos, hints: i.numHints,
      // Errors first, so the twenty shown include them.
      messages: i.messages.filter((m) => m.severity === 0)
        .concat(i.messages.filter((m) => m.severity !== 0)).slice(0, 20),
    }));
    process.exit(i.numErrors > 0 ? 1 : 0);
  })
  .catch((e) => {
    console.error('validator failed: ' + e);
    process.exit(2);
  });
