// The bench's native reference: bench/native.py (onnxruntime in the repository's Python environment, CPU, one thread)
// on the same graphs and step as the page. nativeMsPerStep(models dir) -> { full, baseline } ms per step, or { error }
// naming what is missing and how to get it.

import { execFileSync } from 'node:child_process';
import { existsSync } from 'node:fs';
import { dirname, join, relative, resolve } from 'node:path';
import { fileURLToPath } from 'node:url';

const REPO = resolve(dirname(fileURLToPath(import.meta.url)), '..');
/** The Python environment tools/setup.sh makes (onnxruntime included). */
export const PYTHON = join(REPO, '.venv/bin/python');
const SETUP = 'bash tools/setup.sh';

/** ms per generation step of each variant, or `error` alone. */
export interface NativeMs {
  full?: number;
  baseline?: number;
  error?: string;
}

/** (models dir, steps, threads, python, {variant: {graph file: calls per step}} as the page's loop ran them) -> ms per
 * generation step of bench/native.py, or why there is none. */
export function nativeMsPerStep(models: string, steps = 100, threads = 1, python = PYTHON, calls: Record<string, Record<string, number>> = {}): NativeMs {
  if (!existsSync(python)) return { error: `no ${relative(REPO, python)} (the Python environment with onnxruntime): run ${SETUP}` };
  try {
    const out = execFileSync(python, [join(REPO, 'bench/native.py'), models, String(steps), String(threads), JSON.stringify(calls)], {
      encoding: 'utf8',
      stdio: ['ignore', 'pipe', 'pipe'],
    });
    return JSON.parse(out.trim().split('\n').pop()!);
  } catch (e) {
    // the script's own last line of stderr (e.g. "ModuleNotFoundError: No module named 'onnxruntime'") says more than
    // "Command failed"
    const err = e as Error & { stderr?: string };
    const last = (err.stderr ?? '').trim().split('\n').pop() || err.message.split('\n')[0];
    const hint = /No module named/.test(last) ? ` (${SETUP} installs it)` : '';
    return { error: `bench/native.py with ${relative(REPO, python)}: ${last}${hint}` };
  }
}
