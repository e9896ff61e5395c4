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
        rows.append(
            {
                "group": b["group"],
                "name": b["name"],
                "median": b["stats"]["median"],
                "min": b["stats"]["min"],
                "rounds": b["stats"]["rounds"],
                "extra": b.get("extra_info", {}),
            }
        )
    return data, rows


def fmt_t(s):
    return f"{s * 1e3:.2f} ms" if s < 1 else f"{s:.3f} s"


def machine():
    """CPU model, logical cores and memory of this machine, from /proc."""
    model, cores, mem = platform.processor() or "?", 0, "?"
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            for line in fh:
                if line.startswith("model name"):
                    model = line.split(":", 1)[1].strip()
                    cores += 1
        with open("/proc/meminfo", encoding="utf-8") as fh:
            for line in fh:
                if line.startswith("MemTotal"):
                    mem = f"{int(line.split()[1]) / 2**20:.1f} GiB"
    except OSError:
        pass
    return model, cores, mem


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("json")
    ap.add_argument("--memory", help="JSON line printed by benches/memory_probe.py")
    ap.add_argument("--extra", help="a Markdown file of hand-measured sections, appended after the report")
    ap.add_argument("--note", default="", help="a sentence on the conditions of this run, printed under the machine line")
    ap.add_argument(
        "--command", default="python -m pytest benches/bench_solvers.py --benchmark-enable --benchmark-json=bench.json"
    )
    args = ap.parse_args()
    data, rows = load(args.json)
    mi = data.get("machine_info", {})
    groups = defaultdict(list)
    for r in rows:
        groups[r["group"]].append(r)
    by = {(r["group"], r["name"]): r for r in rows}
    model, cores, mem = machine()
    out = [
        "# Performance",
        "",
        (
            f"Measured with `{args.command}`, then `python benches/report.py bench.json"
            f"{' --memory ...' if args.memory else ''}{' --extra ' + args.extra if args.extra else ''}`."
        ),
        (
            f"Machine: {model}, {cores} logical cores, {mem} memory (shared with other work while measured), "
            f"Python {mi.get('python_version', platform.python_version())}, {data.get('datetime', '')}."
        ),
        *([args.note] if args.note else []),
        "All times are medians of the rounds shown, measured side by side in one run; ratios are what the goals are stated in.",
        (
            "`numpy.copy` of n + 1 float64 (allocating its output) is the memory-bandwidth yardstick; "
            '"per array" divides a call\'s time by the arrays of n + 1 float64 it returns.'
        ),
        "",
    ]

    def med(group, name):
        r = by.get((group, name))
        return None if r is None else r["median"]

    goals = []
    for exp in (7, 8):
        g = f"defaults n=1e+0{exp}"
        copy = med(g, f"test_defaults_copy[1e{exp}]")
        if not copy:
            continue
        for prob in ("boundary", "initial"):
            t = med(g, f"test_defaults_eta_only[1e{exp}-{prob}]")
            if t:
                goals.append(
                    (
                        f'n = 1e{exp}, `solve_modal(derivatives="none")`, other defaults ({prob}): time / copy',
                        t / copy,
                        "<= 1.5",
                        t / copy <= 1.5,
                    )
                )
            t = med(g, f"test_defaults_solve_modal[1e{exp}-{prob}]")
            if t:
                r = t / (3 * copy)
                goals.append(
                    (f"n = 1e{exp}, `solve_modal` every default ({prob}, 3 arrays): time / copy per array", r, "<= 1.5", r <= 1.5)
                )
        rust = med(g, f"test_defaults_solve_modal[1e{exp}-boundary]")
        ref = med(g, f"test_defaults_numpy_reference[1e{exp}]")
        if rust and ref:
            goals.append(
                (f"n = 1e{exp}, every default (boundary): NumPy reference / Rust", ref / rust, ">= 20", ref / rust >= 20)
            )
        for call, dec, target in ((c, d, t) for c in ("free", "forced") for d, t in (("rayleigh", 1.5), ("coupled", 2.0))):
            name = f"test_defaults_{call}_response[1e{exp}-{dec}]"
            t = med(g, name)
            if t:
                arrays = by[(g, name)]["extra"]["arrays"]
                what = "six 2-column arrays" if dec == "rayleigh" else "x, v, a of 2 columns; eta formed when read"
                if call == "forced":
                    what += ", the road's z and z' and the two deflections"
                r = t / (arrays * copy)
                goals.append(
                    (
                        f"n = 1e{exp}, `{call}_response` {dec}, every default (t and {what}, {arrays} of n + 1 float64): time / copy per array (issue 12 item 2)",
                        r,
                        f"<= {target:g}",
                        r <= target,
                    )
                )
    for model_name, points in ((m, p) for m in ("paper", "chain10") for p in ("1e5", "1e6")):
        g = f"peers: {model_name} model free response, 1e+0{points[-1]} output points"
        ctl = by.get((g, f"test_peer_control_initial_response[{points}-{model_name}]"))
        for dec in ("rayleigh", "coupled", "coupled_order3"):
            fr = by.get((g, f"test_peer_free_response[{dec}-{points}-{model_name}]"))
            if ctl and fr:
                r = ctl["median"] / fr["median"]
                ok = r >= 10 and fr["extra"].get("error", 1.0) <= ctl["extra"].get("error", 0.0)
                label = "coupled, order=3 (non-default)" if dec == "coupled_order3" else f"{dec}, every default"
                goals.append(
                    (
                        (
                            f"{model_name} model, {points} output points, `free_response` {label} (error {fr['extra'].get('error', float('nan')):.1e}) vs "
                            f"`control.initial_response` (error {ctl['extra'].get('error', float('nan')):.1e}): control time / ours, "
                            "at no worse error (issue 12 item 3)"
                        ),
                        r,
                        ">= 10",
                        ok,
                    )
                )

    nondefault = []
    g = "non-default: eta only, check_residual=False, n=1e+07"
    copy = med(g, "test_single_copy[1e7]")
    for prob in ("boundary", "initial"):
        rust = med(g, f"test_single_rust[1e7-{prob}]")
        if copy and rust:
            nondefault.append(
                (f"n = 1e7, eta only, check_residual=False ({prob}): time / copy", rust / copy, "<= 4", rust / copy <= 4)
            )
    over = med(g, "test_single_rust_overdamped[1e7]")
    if copy and over:
        nondefault.append(
            ("n = 1e7, overdamped mode, check_residual=False (boundary): time / copy", over / copy, "<= 4", over / copy <= 4)
        )
    bg = "non-default: batch 8 x 1e6, check_residual=False"
    bcopy, brust = med(bg, "test_batch_copy"), med(bg, "test_batch_rust")
    if bcopy and brust:
        nondefault.append(
            ("batch of 8 x 1e6, 2 threads: time / copy of as many float64", brust / bcopy, "<= 2", brust / bcopy <= 2)
        )
    if args.memory:
        mem_probe = json.loads(args.memory)
        ratio = mem_probe["extra_bytes"] / (8 * mem_probe["n"])
        nondefault.append(
            (
                f"memory at n = {mem_probe['n']:.0e}: peak RSS beyond the returned array, in units of 8n bytes",
                ratio,
                "<= 2",
                ratio <= 2,
            )
        )
    for gname in sorted(groups):
        if not gname.startswith("time to"):
            continue
        dop = med(
            gname,
            next(
                (r["name"] for r in groups[gname] if r["name"].startswith("test_accuracy_solve_ivp[") and "DOP853" in r["name"]),
                "",
            ),
        )
        best = min(
            (r for r in groups[gname] if r["name"].startswith("test_accuracy_galerkin")), key=lambda r: r["median"], default=None
        )
        if dop and best and best["extra"].get("error", 1) <= 1e-9:
            nondefault.append(
                (
                    f"{gname}: DOP853 / fastest Galerkin ({best['name'].split('[')[1][:-1]})",
                    dop / best["median"],
                    ">= 10",
                    dop / best["median"] >= 10,
                )
            )

    def table(items):
        rows_ = ["| goal | measured | target | met |", "|---|---|---|---|"]
        rows_ += [f"| {name} | {val:.2f} | {target} | {'yes' if ok else '**no**'} |" for name, val, target, ok in items]
        return rows_

    out += ["## Goals of issue 12: the default calls", "", *table(goals), ""]
    out += ["## Earlier goals (non-default configurations, older issues)", "", *table(nondefault), ""]

    def order(gname):
        return (0 if gname.startswith("defaults") else 1 if gname.startswith("peers") else 2, gname)

    for gname in sorted(groups, key=order):
        rs = sorted(groups[gname], key=lambda r: r["median"])
        base = next((r for r in rs if "copy" in r["name"]), None)
        out += [f"## {gname}", "", "| benchmark | median | rounds | vs copy | per array | details |", "|---|---|---|---|---|---|"]
        for r in rs:
            vs = f"{r['median'] / base['median']:.2f}" if base else ""
            arrays = r["extra"].get("arrays")
            per = f"{r['median'] / base['median'] / arrays:.2f}" if base and arrays else ""
            ex = ", ".join(f"{k}={v:.3g}" if isinstance(v, float) else f"{k}={v}" for k, v in r["extra"].items())
            out.append(f"| `{r['name']}` | {fmt_t(r['median'])} | {r['rounds']} | {vs} | {per} | {ex} |")
        out.append("")
    if args.memory:
        out += ["## Memory", "", f"`python benches/memory_probe.py {json.loads(args.memory)['n']:.0e}`: `{args.memory}`", ""]
    if args.extra:
        with open(args.extra, encoding="utf-8") as fh:
            body = fh.read().split("\n", 1)[1]  # without its own title
        out += [f"## From `{args.extra}`", "", body.strip(), ""]
    print("\n".join(out))


if __name__ == "__main__":
    main()
