// What the A/B can dance beside Nonstop: each comparison is a variant of one model set (src/model/assets.ts), with
// the name the page shows and the file stem its downloads take. The default is the paper's FACT, the predictor the
// banks were made to fix, which freezes where Nonstop does not (models/NOTES.md "The A/B's default pair").
// COMPARISONS: id -> Comparison; DEFAULT_COMPARISON.
import type { ModelSet } from '../model/assets.ts';
import type { Variant } from '../model/manifest.ts';

export interface Comparison {
  /** what the page calls it */
  label: string;
  set: ModelSet;
  variant: Variant;
}

/** id (also the downloads' file stem) -> the comparison, in the order the page lists them. */
export const COMPARISONS = {
  // models/fact/: the paper's regressing FACT predictor, alone and with both banks
  fact: { label: "Paper's FACT", set: 'models/fact', variant: 'baseline' },
  'fact-rb-tb': { label: 'FACT+RB+TB', set: 'models/fact', variant: 'full' },
  // models/: the retrieval predictor of 0.7.0 without banks
  baseline: { label: 'Baseline', set: 'models', variant: 'baseline' },
} as const satisfies Record<string, Comparison>;

export type ComparisonId = keyof typeof COMPARISONS;

export const DEFAULT_COMPARISON: ComparisonId = 'fact';

export function isComparison(id: string): id is ComparisonId {
  return Object.hasOwn(COMPARISONS, id);
}
