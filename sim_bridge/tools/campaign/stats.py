"""Statistics of a campaign report: pass-rate confidence intervals, worst runs, parameter importance.

- Pass rate: k passes of n runs with the 95 % **Wilson score** interval (it stays inside [0, 1] and
  is not degenerate at 0 or n passes, unlike the normal approximation; Clopper-Pearson would be more
  conservative); scipy.stats.binomtest's proportion_ci.
- Importance of a dispersed parameter for the pass/fail map: when some runs pass and some fail,
  |2 AUC - 1| of the parameter separating failed from passed runs (AUC = Mann-Whitney U / (n_f n_p),
  average ranks for ties): 0 = no separation, 1 = a threshold on the parameter alone separates them.
  When all runs pass (or all fail): |Spearman rank correlation| of the parameter with the metric of
  the report's `worst_by` criterion. The two highest-scoring numeric parameters span the map.
"""
from __future__ import annotations

import warnings

import numpy as np
from scipy.stats import binomtest, mannwhitneyu, spearmanr

CONFIDENCE = 0.95


def wilson_interval(k: int, n: int, confidence: float = CONFIDENCE) -> tuple[float, float] | None:
    """The Wilson score interval of k passes in n runs (scipy.stats.binomtest), None for no runs."""
    if n <= 0:
        return None
    ci = binomtest(k, n).proportion_ci(confidence_level=confidence, method="wilson")
    return max(0.0, float(ci.low)), min(1.0, float(ci.high))


def separation_score(x: np.ndarray, failed: np.ndarray) -> float:
    """|2 AUC - 1| of x between failed (True) and passed runs, AUC = Mann-Whitney U / (n_f n_p)
    (scipy.stats.mannwhitneyu, average ranks for ties); NaN x are left out."""
    ok = np.isfinite(x)
    x, failed = x[ok], failed[ok]
    nf, np_ = int(failed.sum()), int((~failed).sum())
    if nf == 0 or np_ == 0:
        return 0.0
    u = mannwhitneyu(x[failed], x[~failed], method="asymptotic").statistic
    return float(abs(2.0 * u / (nf * np_) - 1.0))


def spearman_score(x: np.ndarray, y: np.ndarray) -> float:
    """|Spearman rho| of x and y (scipy.stats.spearmanr) over the finite pairs; 0 for fewer than three
    or a constant input (no correlation to speak of)."""
    ok = np.isfinite(x) & np.isfinite(y)
    if ok.sum() < 3 or np.ptp(x[ok]) == 0 or np.ptp(y[ok]) == 0:
        return 0.0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return float(abs(spearmanr(x[ok], y[ok]).statistic))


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
