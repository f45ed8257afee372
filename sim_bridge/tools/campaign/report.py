"""report.md and report.json of a campaign, the re-flyable TOMLs of its worst runs, and its PNGs.

Per criterion: passes of the runs done, the pass rate with its 95 % Wilson interval, and the `worst`
runs (sim_bridge.tools.campaign.criteria.Criterion.badness), each with the TOML that re-flies it bit for bit
(runs/run-NNNNNN.toml, derived again from the spec, seed and run index) and the exact command
`hsv run --scenario <that file>`. Plots: sim_bridge.tools.campaign.report_plots.
"""
from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from fcs.runtime.process.files import write_atomic
from sim_bridge.tools.campaign.derive import derive_run
from sim_bridge.tools.campaign.report_plots import plot_envelopes, plot_pass_fail_map, plot_settling
from sim_bridge.tools.campaign.spec import CampaignSpec
from sim_bridge.tools.campaign.stats import importance, top_two, wilson_interval
from sim_bridge.tools.cli.rundir import write_json


def refly_command(spec: CampaignSpec, toml_path: Path) -> str:
    cmd = f"hsv run --scenario {toml_path.resolve()}"
    return cmd + (" --mode lockstep" if spec.mode == "lockstep" else "")


def _rate(k: int, n: int) -> dict:
    ci = wilson_interval(k, n)
    return {"passed": k, "failed": n - k, "runs": n, "pass_rate": round(k / n, 6) if n else None,
            "ci95": [round(ci[0], 6), round(ci[1], 6)] if ci else None}


def numeric_params(spec: CampaignSpec, rows: list[dict]) -> dict[str, np.ndarray]:
    """Dispersed columns with numbers that vary (booleans and strings are not on a numeric axis, and
    a seed is an identity, not a magnitude: integer dispersions of a key named *seed* are left out)."""
    seeds = {c for d in spec.dispersions if d.kind == "integer" and d.parts and "seed" in str(d.parts[-1])
             for c in d.columns()}
    out = {}
    for col in spec.dispersion_columns():
        if col in seeds:
            continue
        vals = [r.get(col) for r in rows]
        if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in vals):
            x = np.asarray(vals, dtype=float)
            if len(np.unique(x)) > 1:
                out[col] = x
    return out


def _limit_of(c, row: dict) -> float | None:
    lo, hi = c.limits(row)
    v = hi if hi is not None else lo
    return None if v is None or math.isnan(v) else round(v, 6)


def _spread(c, rows: list[dict]) -> dict:
    """The metric's range over the runs judged (and the per-run limits' range): what a reader compares."""
    vals = [r.get(c.metric) for r in rows if isinstance(r.get(c.metric), (int, float))
            and not isinstance(r.get(c.metric), bool)]
    out = {"value_min": min(vals), "value_max": max(vals)} if vals else {}
    lims = [x for x in (_limit_of(c, r) for r in rows) if x is not None] if c.per_run else []
    if lims:
        out.update(limit_min=min(lims), limit_max=max(lims))
    return out


def _metric_array(rows: list[dict], metric: str) -> np.ndarray:
    return np.asarray([r.get(metric) if isinstance(r.get(metric), (int, float)) else np.nan for r in rows],
                      dtype=float)


def build_report(spec: CampaignSpec, folder: Path, rows: list[dict], histories: dict[int, dict],
                 info: dict) -> dict:
    """Write report.json, report.md, runs/*.toml and the PNGs into `folder`; returns the JSON."""
    folder = Path(folder)
    rows = sorted(rows, key=lambda r: r["run"])
    n = len(rows)
    ok_rows = [r for r in rows if not r.get("error")]
    crit = []
    worst: dict[str, list] = {}
    runs_dir = folder / "runs"
    written: dict[int, Path] = {}
    for c in spec.criteria:
        judged = [r for r in rows if r.get("error") or r.get(c.column) is not None]   # `when` leaves some out
        k = sum(1 for r in judged if r.get(c.column))
        entry = {"name": c.name, "metric": c.metric, "limit": c.describe(), "missing": c.missing,
                 **_rate(k, len(judged)), **_spread(c, [r for r in judged if not r.get("error")])}
        crit.append(entry)
        # equals (e.g. diverged == false): only the runs that fail are "worst"; the others are all alike
        cands = [r for r in ok_rows if r.get(c.column) is not None]
        cands = [r for r in cands if not r.get(c.column)] if c.equals is not None else cands
        ranked = sorted(cands, key=lambda r: (-c.badness(r), r["run"]))[: spec.worst]
        lst = []
        for r in ranked:
            i = r["run"]
            if i not in written:
                runs_dir.mkdir(exist_ok=True)
                path = runs_dir / f"run-{i:06d}.toml"
                write_atomic(path, derive_run(spec, i).toml)
                written[i] = path
            lst.append({"run": i, "seed": r["seed"], "value": r.get(c.metric), "passed": bool(r.get(c.column)),
                        **({"limit": _limit_of(c, r)} if c.per_run else {}),
                        "dispersed": {col: r.get(col) for col in spec.dispersion_columns()},
                        "toml": str(written[i].relative_to(folder)), "command": refly_command(spec, written[i])})
        worst[c.name] = lst
    overall = _rate(sum(1 for r in rows if r.get("pass")), n)
    params = numeric_params(spec, ok_rows)
    failed = np.asarray([not r.get("pass") for r in ok_rows], dtype=bool)
    metric = spec.criterion(spec.worst_by).metric if spec.criteria else None
    method, scores = importance(params, failed, _metric_array(ok_rows, metric) if metric else None)
    axes = top_two(scores)
    plots = {}
    if ok_rows:
        worst_run = worst[spec.worst_by][0]["run"] if spec.criteria and worst.get(spec.worst_by) else None
        plots["envelopes"] = plot_envelopes(histories, worst_run, spec.worst_by, folder / "envelopes.png").name
        settle = plot_settling(spec, ok_rows, params, folder / "settling.png")
        if settle is not None:
            plots["settling"] = settle.name
        pf = plot_pass_fail_map(ok_rows, params, axes, metric, scores, folder / "pass_fail_map.png")
        if pf is not None:
            plots["pass_fail_map"] = pf.name
    report = {
        "campaign": {**info, "name": spec.name, "description": spec.description, "base": spec.base_ref,
                     "runs": spec.runs, "done": n, "complete": n == spec.runs, "seed": spec.seed, "mode": spec.mode,
                     "digest": spec.digest},
        "dispersions": [{"name": d.name, "dist": d.kind, "key": d.key_text, "op": d.op, **d.describe()}
                        for d in spec.dispersions],
        "ci_method": "Wilson score interval, 95 %",
        "overall": overall,
        "criteria": crit,
        "errors": [{"run": r["run"], "error": r["error"]} for r in rows if r.get("error")],
        "worst": worst,
        "importance": {"method": method, "scores": {k: round(v, 4) for k, v in scores.items()},
                       "pass_fail_map_axes": axes},
        "plots": plots,
    }
    write_json(folder / "report.json", report)
    write_atomic(folder / "report.md", format_markdown(report))
    return report


def _pct(x) -> str:
    return "-" if x is None else f"{100 * x:.1f} %"


def _val(v) -> str:
    if v is None:
        return "none"
    if isinstance(v, float):
        return f"{v:.4g}" if math.isfinite(v) else str(v)
    return str(v)


def format_markdown(rep: dict) -> str:
    c = rep["campaign"]
    status = "complete" if c["complete"] else f"**incomplete: {c['done']} of {c['runs']} runs** (resume with " \
                                                 "`hsv campaign --resume <this folder>`)"
    lines = [f"# Campaign {c['name']}", "", *([c["description"], ""] if c.get("description") else []),
             f"Base scenario `{c['base']}`, {c['runs']} runs, seed {c['seed']}, mode {c['mode']}: {status}.",
             f"Wall time {c.get('wall_s', '-')} s on {c.get('workers', '-')} worker(s) "
             f"({c.get('engine', '-')}); spec digest `{c['digest'][:16]}`.", "",
             "## Pass rates", "", f"95 % confidence intervals: {rep['ci_method']}.", "",
             "| criterion | limit | passed | runs | pass rate | 95 % CI | values (runs judged) |",
             "|---|---|---|---|---|---|---|"]
    for cr in rep["criteria"]:
        ci = cr["ci95"]
        spread = f"{_val(cr['value_min'])} .. {_val(cr['value_max'])}" if "value_min" in cr else "-"
        if "limit_min" in cr:
            spread += f" (limits {_val(cr['limit_min'])} .. {_val(cr['limit_max'])})"
        lines.append(f"| {cr['name']} | `{cr['limit']}` (missing: {cr['missing']}) | {cr['passed']} | {cr['runs']} | "
                     f"{_pct(cr['pass_rate'])} | {_pct(ci[0]) if ci else '-'} .. {_pct(ci[1]) if ci else '-'} | "
                     f"{spread} |")
    o = rep["overall"]
    ci = o["ci95"]
    lines.append(f"| **all** | every criterion | {o['passed']} | {o['runs']} | {_pct(o['pass_rate'])} | "
                 f"{_pct(ci[0]) if ci else '-'} .. {_pct(ci[1]) if ci else '-'} | - |")
    if rep["errors"]:
        lines += ["", f"{len(rep['errors'])} run(s) raised an error (counted as failures): "
                  + ", ".join(str(e["run"]) for e in rep["errors"][:20])]
    lines += ["", "## Dispersions", "", "| name | dist | key | op | parameters |", "|---|---|---|---|---|"]
    for d in rep["dispersions"]:
        params = ", ".join(f"{k} = {v}" for k, v in d.items() if k not in ("name", "dist", "key", "op"))
        lines.append(f"| {d['name']} | {d['dist']} | `{d['key']}` | {d['op']} | {params} |")
    for name, lst in rep["worst"].items():
        lines += ["", f"## Worst runs: {name}", ""]
        if not lst:
            lines.append("No run failed this criterion.")
            continue
        per_run = any("limit" in w for w in lst)
        lines += ["| run | value | " + ("limit | " if per_run else "") + "passed | re-fly |",
                  "|---|---|" + ("---|" if per_run else "") + "---|---|"]
        for w in lst:
            lim = f"{_val(w.get('limit'))} | " if per_run else ""
            lines.append(f"| {w['run']} | {_val(w['value'])} | {lim}{'yes' if w['passed'] else 'no'} | `{w['command']}` |")
    imp = rep["importance"]
    if imp["scores"]:
        lines += ["", "## Which parameters matter", "", f"Score: {imp['method']}.", "",
                  "| parameter | score |", "|---|---|"]
        for k, v in sorted(imp["scores"].items(), key=lambda kv: -kv[1]):
            lines.append(f"| {k} | {v:.3f} |")
    for key, title in (("envelopes", "Envelopes"), ("settling", "Settling time versus the dispersed parameters"),
                       ("pass_fail_map", "Pass/fail map")):
        if key in rep["plots"]:
            lines += ["", f"## {title}", "", f"![{key}]({rep['plots'][key]})"]
    return "\n".join(lines) + "\n"
