// Validates a .glb/.gltf with the Khronos glTF-Validator; prints the report summary as
// JSON and exits 1 when it has errors. Usage: node scripts/validate-gltf.js FILE
const fs = require('fs');
const path = require('path');
const validatorPath = path.join(__dirname, '..', '.tools', 'node_modules', 'gltf-validator');
const validator = require(validatorPath);
const file = process.argv[2];
const data = new Uint8Array(fs.readFileSync(file));
validator.validateBytes(data, {
  uri: file,
  externalResourceFunction: (uri) => new Promise((resolve, reject) => {
    try { resolve(new Uint8Array(fs.readFileSync(path.join(path.dirname(file), decodeURIComponent(uri))))); }
    catch (e) { reject(e.toString()); }
  }),
}).then((report) => {
  const i = report.issues;
  console.log(JSON.stringify({errors: i.numErrors, warnings: i.numWarnings, infos: i.numInfos,
    messages: i.messages.filter(m => m.severity <= 1).slice(0, 10)}));
  process.exit(i.numErrors > 0 ? 1 : 0);
}, (err) => { console.error(err); process.exit(2); });
