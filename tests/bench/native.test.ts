// bench/native.ts: the native row names what is missing when the Python environment is not there.

import { describe, expect, it } from 'vitest';
import { nativeMsPerStep, PYTHON } from '../../bench/native.ts';

describe('nativeMsPerStep', () => {
  it('without .venv names the missing Python environment and how to make it', () => {
    const r = nativeMsPerStep('models', 1, 1, PYTHON.replace('.venv', '.venv-missing'));
    expect(r.full).toBeUndefined();
    expect(r.error).toBe('no .venv-missing/bin/python (the Python environment with onnxruntime): run bash tools/setup.sh');
  });
  it('a failing script reports its own last line of stderr, not "Command failed"', () => {
    const r = nativeMsPerStep('no-such-models-dir', 1, 1, process.execPath); // node cannot run native.py
    expect(r.error).toMatch(/^bench\/native.py with \S+: \S/);
    expect(r.error).not.toMatch(/Command failed/);
  });
});
