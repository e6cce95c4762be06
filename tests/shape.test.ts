// The source's shape (issue 27): no function in src/ longer than 120 lines (from its first line to its last, arrow
// functions and methods included), and no import cycle among src/ modules (type-only imports count). The parsing is
// tests/shape.ts (the TypeScript compiler API); `npx tsx tests/shape.ts` prints the same.
import { mkdtempSync, rmSync, writeFileSync } from 'node:fs';
import { tmpdir } from 'node:os';
import { join, relative, resolve } from 'node:path';
import { describe, expect, it } from 'vitest';
import { functionLengths, importCycles, importGraph, sourceFiles } from './shape.ts';

const ROOT = resolve(import.meta.dirname, '..');
const MAX_LINES = 120;
const files = sourceFiles(join(ROOT, 'src'));

describe('the shape of src/', () => {
  it('reads the source: every module, and its functions', () => {
    expect(files.length).toBeGreaterThan(50);
    expect(functionLengths(files, ROOT).length).toBeGreaterThan(500);
  });

  it(`no function is longer than ${MAX_LINES} lines`, () => {
    const long = functionLengths(files, ROOT)
      .filter((f) => f.lines > MAX_LINES)
      .sort((a, b) => b.lines - a.lines)
      .map((f) => `${f.file}:${f.line} ${f.name} is ${f.lines} lines (at most ${MAX_LINES}: split it into named steps)`);
    expect(long, long.join('\n')).toEqual([]);
  });

  it('no import cycle among src/ modules (type-only imports included)', () => {
    const cycles = importCycles(importGraph(files)).map((c) => `import cycle: ${c.map((f) => relative(ROOT, f)).join(' -> ')}`);
    expect(cycles, cycles.join('\n')).toEqual([]);
  });

  it('the checks find a long method and a type-only cycle, and name them', () => {
    const dir = mkdtempSync(join(tmpdir(), 'shape-'));
    try {
      const body = Array.from({ length: MAX_LINES }, (_, i) => `    x += ${i};`).join('\n');
      writeFileSync(
        join(dir, 'a.ts'),
        `import type { B } from './b.ts';\nexport type A = { b: B };\nexport class K {\n  long(x: number) {\n${body}\n    return x;\n  }\n}\n`,
      );
      writeFileSync(join(dir, 'b.ts'), `import type { A } from './a.ts';\nexport type B = { a?: A };\nexport const f = () => 1;\n`);
      const fixture = sourceFiles(dir);
      const long = functionLengths(fixture, dir).filter((f) => f.lines > MAX_LINES);
      expect(long).toEqual([{ file: 'a.ts', line: 4, name: 'K.long', lines: MAX_LINES + 3 }]);
      expect(importCycles(importGraph(fixture)).map((c) => c.map((f) => relative(dir, f)))).toEqual([['a.ts', 'b.ts', 'a.ts']]);
    } finally {
      rmSync(dir, { recursive: true, force: true });
    }
  });
});
