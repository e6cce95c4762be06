// Browser tests: Node-side vitest files that drive headless chromium (tests/browser/harness.ts). One worker, one file
// at a time (2 cores, each test starts its own chromium and vite), long timeouts. Run: npm run test:browser.
import { resolve } from 'node:path';
import { defineConfig } from 'vitest/config';

export default defineConfig({
  root: resolve(import.meta.dirname, '../..'),
  test: {
    include: ['tests/browser/**/*.browser.test.ts'],
    testTimeout: 300_000,
    hookTimeout: 180_000,
    fileParallelism: false,
    maxWorkers: 1,
  },
});
