// actionlint (its WebAssembly build, npm's `actionlint`) over the workflow files named.
// Prints one line per problem, file:line:column: message [kind], and exits 1 if any.
// Run by tests/test_workflows.py with NODE_PATH at .venv/node/node_modules.
const fs = require("fs");
const { createLinter } = require("actionlint");

createLinter().then((lint) => {
  let problems = 0;
  for (const path of process.argv.slice(2)) {
    for (const r of lint(fs.readFileSync(path, "utf8"), path)) {
      console.log(`${r.file}:${r.line}:${r.column}: ${r.message} [${r.kind}]`);
      problems += 1;
    }
  }
  process.exit(problems ? 1 : 0);
});
