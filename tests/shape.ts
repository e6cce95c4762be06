// The source's shape (issue 27), read with the TypeScript compiler API: the functions in src/ longer than a limit
// (from the first line of the function, its leading comment excluded, to its last), and the import cycles among
// src/ modules (type-only imports and re-exports count). tests/shape.test.ts fails on either;
// `npx tsx tests/shape.ts` prints both.
import { readdirSync, readFileSync } from 'node:fs';
import { dirname, join, relative, resolve } from 'node:path';
import ts from 'typescript';

/** a function in a source file: where it starts, its name (as the reader would find it) and its length in lines */
export interface FunctionLength {
  file: string; // relative to the root's parent (e.g. src/app/session.ts)
  line: number; // 1-based first line
  name: string;
  lines: number;
}

/** every .ts file under `dir`, sorted (declaration files left out) */
export function sourceFiles(dir: string): string[] {
  const out: string[] = [];
  for (const e of readdirSync(dir, { withFileTypes: true })) {
    const p = join(dir, e.name);
    if (e.isDirectory()) out.push(...sourceFiles(p));
    else if (e.name.endsWith('.ts') && !e.name.endsWith('.d.ts')) out.push(p);
  }
  return out.sort();
}

function parse(file: string): ts.SourceFile {
  return ts.createSourceFile(file, readFileSync(file, 'utf8'), ts.ScriptTarget.Latest, true, ts.ScriptKind.TS);
}

// function-like node -> a name a reader can find: its own, the variable, property or class member it is assigned to,
// else "(anonymous)"; methods are Class.method
function functionName(node: ts.FunctionLikeDeclaration): string {
  const own = node.name && ts.isIdentifier(node.name) ? node.name.text : node.name?.getText();
  const parent = node.parent;
  let name = own;
  if (!name && parent) {
    if (ts.isVariableDeclaration(parent) || ts.isPropertyAssignment(parent) || ts.isPropertyDeclaration(parent)) name = parent.name.getText();
    else if (ts.isCallExpression(parent)) name = `(callback of ${parent.expression.getText().slice(0, 40)})`;
  }
  if (ts.isConstructorDeclaration(node)) name = 'constructor';
  const cls = ts.isClassLike(parent) ? parent.name?.text : undefined;
  return cls ? `${cls}.${name ?? '(anonymous)'}` : (name ?? '(anonymous)');
}

/** the length in lines of every function, arrow function, method, accessor and constructor in `files` */
export function functionLengths(files: string[], base: string): FunctionLength[] {
  const out: FunctionLength[] = [];
  for (const file of files) {
    const sf = parse(file);
    const visit = (node: ts.Node): void => {
      if (ts.isFunctionLike(node) && 'body' in node && node.body) {
        const f = node as ts.FunctionLikeDeclaration;
        const start = sf.getLineAndCharacterOfPosition(f.getStart(sf)).line;
        const end = sf.getLineAndCharacterOfPosition(f.getEnd()).line;
        out.push({ file: relative(base, file), line: start + 1, name: functionName(f), lines: end - start + 1 });
      }
      ts.forEachChild(node, visit);
    };
    visit(sf);
  }
  return out;
}

// file -> the relative modules it imports or re-exports, resolved to files (type-only ones too; packages left out)
function localImports(file: string): string[] {
  const sf = parse(file);
  const specs: string[] = [];
  for (const s of sf.statements) {
    if ((ts.isImportDeclaration(s) || ts.isExportDeclaration(s)) && s.moduleSpecifier && ts.isStringLiteral(s.moduleSpecifier))
      specs.push(s.moduleSpecifier.text);
    if (ts.isImportEqualsDeclaration(s) && ts.isExternalModuleReference(s.moduleReference) && ts.isStringLiteral(s.moduleReference.expression))
      specs.push(s.moduleReference.expression.text);
  }
  // import('...') types and dynamic imports count as well
  const visit = (node: ts.Node): void => {
    if (ts.isImportTypeNode(node) && ts.isLiteralTypeNode(node.argument) && ts.isStringLiteral(node.argument.literal)) specs.push(node.argument.literal.text);
    if (ts.isCallExpression(node) && node.expression.kind === ts.SyntaxKind.ImportKeyword && node.arguments[0] && ts.isStringLiteral(node.arguments[0]))
      specs.push(node.arguments[0].text);
    ts.forEachChild(node, visit);
  };
  visit(sf);
  return specs.filter((m) => m.startsWith('.')).map((m) => resolve(dirname(file), m.replace(/\?.*$/, '')));
}

/** the import graph of `files` (edges only to files in the set) */
export function importGraph(files: string[]): Map<string, string[]> {
  const known = new Set(files);
  return new Map(files.map((f) => [f, [...new Set(localImports(f))].filter((to) => known.has(to))]));
}

/** the graph's cycles, one per strongly connected component with more than one module (or a module importing
 * itself), each as a path a -> b -> ... -> a through that component */
export function importCycles(graph: Map<string, string[]>): string[][] {
  // Tarjan's strongly connected components
  const index = new Map<string, number>(),
    low = new Map<string, number>(),
    stack: string[] = [],
    onStack = new Set<string>(),
    components: string[][] = [];
  let next = 0;
  const connect = (v: string): void => {
    index.set(v, next);
    low.set(v, next++);
    stack.push(v);
    onStack.add(v);
    for (const w of graph.get(v) ?? []) {
      if (!index.has(w)) {
        connect(w);
        low.set(v, Math.min(low.get(v)!, low.get(w)!));
      } else if (onStack.has(w)) low.set(v, Math.min(low.get(v)!, index.get(w)!));
    }
    if (low.get(v) === index.get(v)) {
      const c: string[] = [];
      let w: string;
      do {
        w = stack.pop()!;
        onStack.delete(w);
        c.push(w);
      } while (w !== v);
      components.push(c);
    }
  };
  for (const v of graph.keys()) if (!index.has(v)) connect(v);
  return components.filter((c) => c.length > 1 || (graph.get(c[0]) ?? []).includes(c[0])).map((c) => cyclePath(graph, new Set(c)));
}

// a strongly connected component -> one cycle through its first module (breadth-first, so the shortest)
function cyclePath(graph: Map<string, string[]>, members: Set<string>): string[] {
  const start = [...members].sort()[0];
  const from = new Map<string, string>();
  const queue = [start];
  while (queue.length) {
    const v = queue.shift()!;
    for (const w of graph.get(v) ?? []) {
      if (!members.has(w)) continue;
      if (w === start) {
        const path = [start];
        for (let u = v; u !== start; u = from.get(u)!) path.splice(1, 0, u);
        return [...path, start];
      }
      if (!from.has(w)) {
        from.set(w, v);
        queue.push(w);
      }
    }
  }
  return [start, start];
}

if (process.argv[1] && resolve(process.argv[1]) === resolve(import.meta.filename)) {
  const root = resolve(import.meta.dirname, '..');
  const files = sourceFiles(join(root, 'src'));
  const max = Number(process.argv[2] ?? 120);
  const long = functionLengths(files, root)
    .filter((f) => f.lines > max)
    .sort((a, b) => b.lines - a.lines);
  for (const f of long) console.log(`${f.file}:${f.line} ${f.name}: ${f.lines} lines`);
  for (const c of importCycles(importGraph(files))) console.log(`cycle: ${c.map((f) => relative(root, f)).join(' -> ')}`);
}
