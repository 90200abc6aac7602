// Validate a .glb with the Khronos glTF validator (npm: gltf-validator) and print the
// counts as JSON; exit 1 on any error. Run by tests/test_capture_cli.py.
const fs = require("fs");
const validator = require("gltf-validator");
const data = new Uint8Array(fs.readFileSync(process.argv[2]));
validator.validateBytes(data).then((report) => {
  const issues = report.issues;
  console.log(JSON.stringify({
    errors: issues.numErrors,
    warnings: issues.numWarnings,
    messages: issues.messages.slice(0, 10).map((m) => `${m.severity} ${m.code} ${m.pointer || ""} ${m.message}`),
  }));
  process.exit(issues.numErrors ? 1 : 0);
}).catch((e) => { console.error(String(e)); process.exit(2); });
