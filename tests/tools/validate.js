// Usage: node validate.js FILE — runs the Khronos glTF-Validator (npm gltf-validator, installed in
// .tools/ by scripts/setup.sh) and prints "errors=N warnings=M", then the first errors.
const fs = require('fs');
const path = require('path');
const validator = require(path.join(__dirname, '../../.tools/node_modules/gltf-validator'));
const file = process.argv[2];
const data = new Uint8Array(fs.readFileSync(file));
validator.validateBytes(data, {
  uri: path.basename(file),
  externalResourceFunction: (uri) => new Promise((resolve, reject) => {
    try { resolve(new Uint8Array(fs.readFileSync(path.join(path.dirname(file), decodeURIComponent(uri))))); }
    catch (e) { reject(e.toString()); }
  }),
}).then((report) => {
  const errs = report.issues.messages.filter((m) => m.severity === 0);
  console.log(`errors=${report.issues.numErrors} warnings=${report.issues.numWarnings}`);
  for (const m of errs.slice(0, 10)) console.log(`${m.code} ${m.pointer || ''} ${m.message}`);
}).catch((e) => { console.log('errors=1 validator failed: ' + e); });
