"""Statistics of a campaign report: pass-rate confidence intervals, worst runs, parameter importance.

- Pass rate: k passes of n runs with the 95 % **Wilson score** interval (it stays inside [0, 1] and
  is not degenerate at 0 or n passes, unlike the normal approximation; Clopper-Pearson would be more
  conservative).
- Importance of a dispersed parameter for the pass/fail map: when some runs pass and some fail,
  |2 AUC - 1| of the parameter separating failed from passed runs (AUC = Mann-Whitney U / (n_f n_p),
  average ranks for ties): 0 = no separation, 1 = a threshold on the parameter alone separates them.
  When all runs pass (or all fail): |Spearman rank correlation| of the parameter with the metric of
  the report's `worst_by` criterion. The two highest-scoring numeric parameters span the map.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.stats import rankdata

Z95 = 1.959963984540054


def wilson_interval(k: int, n: int, z: float = Z95) -> tuple[float, float] | None:
    if n <= 0:
        return None
    p = k / n
    denom = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return max(0.0, centre - half), min(1.0, centre + half)


def separation_score(x: np.ndarray, failed: np.ndarray) -> float:
    """|2 AUC - 1| of x between failed (True) and passed runs; NaN x are left out."""
    ok = np.isfinite(x)
    x, failed = x[ok], failed[ok]
    nf, np_ = int(failed.sum()), int((~failed).sum())
    if nf == 0 or np_ == 0:
        return 0.0
    r = rankdata(x)
    u = r[failed].sum() - nf * (nf + 1) / 2.0
    return float(abs(2.0 * u / (nf * np_) - 1.0))


def spearman_score(x: np.ndarray, y: np.ndarray) -> float:
    ok = np.isfinite(x) & np.isfinite(y)
    if ok.sum() < 3:
        return 0.0
    rx, ry = rankdata(x[ok]), rankdata(y[ok])
    if np.std(rx) == 0 or np.std(ry) == 0:
        return 0.0
    return float(abs(np.corrcoef(rx, ry)[0, 1]))


def importance(params: dict[str, np.ndarray], failed: np.ndarray, metric: np.ndarray | None) -> tuple[str, dict]:
    """(method, {param: score}) for the numeric dispersed parameters."""
    both = failed.any() and (~failed).any()
    scores = {}
    for name, x in params.items():
        if both:
            scores[name] = separation_score(x, failed)
        elif metric is not None:
            scores[name] = spearman_score(x, metric)
        else:
            scores[name] = 0.0
    method = ("|2 AUC - 1| separating failed from passed runs" if both
              else "|Spearman rho| with the worst_by criterion's metric (no run failed)" if not failed.any()
              else "|Spearman rho| with the worst_by criterion's metric (every run failed)")
    return method, scores


def top_two(scores: dict[str, float]) -> list[str]:
    """The two highest scores (ties: the order of the spec)."""
    order = sorted(range(len(scores)), key=lambda i: (-list(scores.values())[i], i))
    names = list(scores)
    return [names[i] for i in order[:2]]
