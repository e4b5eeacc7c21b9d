// Build the viewer's script: src/main.js with three.js bundled and minified into
// dist/viewer.js. The bundle is committed and embedded, with src/index.html, in the `uru3`
// binary at compile time (crates/uru3-cli/src/cmd/serve.rs), so building the binary needs
// neither npm nor the network; CI rebuilds it with `npm ci && npm run build` and checks that
// nothing changed.
import { build } from 'esbuild';
import { mkdirSync } from 'node:fs';

mkdirSync('dist', { recursive: true });
await build({
  entryPoints: ['src/main.js'],
  bundle: true,
  minify: true,
  format: 'iife',
  target: 'es2020',
  legalComments: 'eof',
  outfile: 'dist/viewer.js',
  logLevel: 'warning',
});
