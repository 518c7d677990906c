// Validate the stream's AsyncAPI document with the AsyncAPI parser (npm
// @asyncapi/parser, its spec schema and its ruleset):
//   node tests/e2e/validate_asyncapi.mjs [FILE]   (default: api/asyncapi.yaml)
// Prints every diagnostic (errors, warnings, then the rest) and exits
// non-zero when there is any error, or when the document does not parse.
import { resolve, dirname } from 'node:path';
import { fileURLToPath } from 'node:url';
import { Parser, fromFile, DiagnosticSeverity } from '@asyncapi/parser';

const here = dirname(fileURLToPath(import.meta.url));
const file = resolve(process.argv[2] ?? resolve(here, '../../api/asyncapi.yaml'));

const names = {
  [DiagnosticSeverity.Error]: 'error',
  [DiagnosticSeverity.Warning]: 'warning',
  [DiagnosticSeverity.Information]: 'info',
  [DiagnosticSeverity.Hint]: 'hint',
};

const parser = new Parser();
let parsed;
try {
  parsed = await fromFile(parser, file).parse();
} catch (e) {
  console.log(`error: ${file}: ${e.message}`);
  process.exit(1);
}
const { document, diagnostics } = parsed;
const sorted = [...diagnostics].sort((a, b) => a.severity - b.severity);
for (const d of sorted) {
  const where = d.path && d.path.length ? d.path.join('.') : '(document)';
  const line = d.range ? `:${d.range.start.line + 1}` : '';
  console.log(`${names[d.severity] ?? d.severity} ${d.code} at ${where}${line}: ${d.message}`);
}
const count = (s) => diagnostics.filter((d) => d.severity === s).length;
const errors = count(DiagnosticSeverity.Error);
const warnings = count(DiagnosticSeverity.Warning);
if (document) {
  const channels = document.channels().length;
  const operations = document.operations().length;
  const messages = document.components().messages().length;
  console.log(`${file}: AsyncAPI ${document.version()}, ${channels} channel(s), ${operations} operation(s), ${messages} message(s); ${errors} error(s), ${warnings} warning(s)`);
} else {
  console.log(`${file}: does not parse; ${errors} error(s), ${warnings} warning(s)`);
}
if (errors > 0 || !document) process.exit(1);
