// node tests/asyncapi/check.mjs docs/asyncapi.yaml: the AsyncAPI project's parser on the document; prints
// every diagnostic (severity code path: message) and exits 1 if any is an error.
import { Parser } from '@asyncapi/parser';
import fs from 'fs';

const { diagnostics } = await new Parser().parse(fs.readFileSync(process.argv[2], 'utf8'));
const names = ['error', 'warning', 'information', 'hint'];
for (const d of diagnostics) console.log(`${names[d.severity]} ${d.code} ${d.path.join('.')}: ${d.message}`);
process.exit(diagnostics.some(d => d.severity === 0) ? 1 : 0);
