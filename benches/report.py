"""Turn a pytest-benchmark JSON file into docs/performance.md (goals of the speed issue as
measured ratio vs target).

    python -m pytest benches/bench_solvers.py --benchmark-enable --benchmark-json=bench.json
    python benches/report.py bench.json --memory "$(python benches/memory_probe.py 1e8)" > docs/performance.md
"""

from __future__ import annotations

import argparse
import json
import platform
from collections import defaultdict


def load(path):
    with open(path, encoding="utf-8") as fh:
        data = json.load(fh)
    rows = []
    for b in data["benchmarks"]:
        rows.append({"group": b["group"], "name": b["name"], "median": b["stats"]["median"],
                     "min": b["stats"]["min"], "rounds": b["stats"]["rounds"], "extra": b.get("extra_info", {})})
    return data, rows


def fmt_t(s):
    return f"{s * 1e3:.2f} ms" if s < 1 else f"{s:.3f} s"


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("json")
    ap.add_argument("--memory", help="JSON line printed by benches/memory_probe.py")
    ap.add_argument("--command", default="python -m pytest benches/bench_solvers.py --benchmark-enable --benchmark-json=bench.json")
    args = ap.parse_args()
    data, rows = load(args.json)
    mi = data.get("machine_info", {})
    groups = defaultdict(list)
    for r in rows:
        groups[r["group"]].append(r)
    by = {(r["group"], r["name"]): r for r in rows}
    out = ["# Performance", "",
           f"Measured with `{args.command}`, then `python benches/report.py bench.json --memory ...`.",
           f"Machine: {mi.get('cpu', {}).get('brand_raw', platform.processor())}, {mi.get('cpu', {}).get('count', '?')} cores, "
           f"Python {mi.get('python_version', platform.python_version())}, {data.get('datetime', '')}.",
           "All times are medians of the rounds shown, measured side by side in one run; ratios are what the goals are stated in.",
           ""]

    def med(group, name):
        r = by.get((group, name))
        return None if r is None else r["median"]

    goals = []
    g = "single n=1e+07"
    copy = med(g, "test_single_copy[1e7]")
    for prob in ("boundary", "initial"):
        rust = med(g, f"test_single_rust[1e7-{prob}]")
        if copy and rust:
            goals.append((f"one system, n = 1e7, eta only ({prob}): time / numpy.copy", rust / copy, "<= 4", rust / copy <= 4))
    rust = med(g, "test_single_rust[1e7-boundary]")
    ref = med(g, "test_single_numpy_reference[1e7]")
    if rust and ref:
        goals.append(("one system, n = 1e7: NumPy reference / Rust", ref / rust, ">= 20", ref / rust >= 20))
    over = med(g, "test_single_rust_overdamped[1e7]")
    if copy and over:
        goals.append(("one system, n = 1e7, overdamped mode (boundary): time / numpy.copy", over / copy, "<= 4", over / copy <= 4))
    bcopy, brust = med("batch 8 x 1e6", "test_batch_copy"), med("batch 8 x 1e6", "test_batch_rust")
    if bcopy and brust:
        goals.append(("batch of 8 x 1e6, 2 threads: time / numpy.copy of as many float64", brust / bcopy, "<= 2", brust / bcopy <= 2))
    if args.memory:
        mem = json.loads(args.memory)
        ratio = mem["extra_bytes"] / (8 * mem["n"])
        goals.append((f"memory at n = {mem['n']:.0e}: peak RSS beyond the returned array, in units of 8n bytes", ratio, "<= 2", ratio <= 2))
    for gname in sorted(groups):
        if not gname.startswith("time to"):
            continue
        dop = med(gname, next((r["name"] for r in groups[gname] if r["name"].startswith("test_accuracy_solve_ivp[") and "DOP853" in r["name"]), ""))
        best = min((r for r in groups[gname] if r["name"].startswith("test_accuracy_galerkin")), key=lambda r: r["median"], default=None)
        if dop and best and best["extra"].get("error", 1) <= 1e-9:
            goals.append((f"{gname}: DOP853 / fastest Galerkin ({best['name'].split('[')[1][:-1]})", dop / best["median"], ">= 10", dop / best["median"] >= 10))

    out += ["## Goals", "", "| goal | measured | target | met |", "|---|---|---|---|"]
    for name, val, target, ok in goals:
        out.append(f"| {name} | {val:.2f} | {target} | {'yes' if ok else '**no**'} |")
    out.append("")
    for gname in sorted(groups):
        rs = sorted(groups[gname], key=lambda r: r["median"])
        base = next((r for r in rs if "copy" in r["name"]), None)
        out += [f"## {gname}", "", "| benchmark | median | rounds | vs copy | details |", "|---|---|---|---|---|"]
        for r in rs:
            vs = f"{r['median'] / base['median']:.2f}" if base else ""
            ex = ", ".join(f"{k}={v:.3g}" if isinstance(v, float) else f"{k}={v}" for k, v in r["extra"].items())
            out.append(f"| `{r['name']}` | {fmt_t(r['median'])} | {r['rounds']} | {vs} | {ex} |")
        out.append("")
    if args.memory:
        out += ["## Memory", "", f"`python benches/memory_probe.py {json.loads(args.memory)['n']:.0e}`: `{args.memory}`", ""]
    print("\n".join(out))


if __name__ == "__main__":
    main()
