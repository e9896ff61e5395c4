"""Print the "Forced response, coupled" section of docs/performance.md from the JSON of
benches/bench_coupled_forced.py:

    python -m pytest benches/bench_coupled_forced.py --benchmark-enable --benchmark-json=forced.json
    python benches/report_coupled_forced.py forced.json
"""

from __future__ import annotations

import argparse
import json
import re
from collections import defaultdict

# Arrays of (n + 1) x 2 float64 each call returns (the copy baseline copies three).
ARRAYS = {
    "test_copy_three_arrays": 3,
    "test_galerkin_order3": 3,
    "test_galerkin_order3_x_only": 1,
    # x, v, a + 4 single columns (ground, ground velocity, suspension and tyre deflection); the
    # modal coordinates of the coupled path are formed only when read
    "test_forced_response_coupled_ground": 5,
    "test_control_forced_response": 1,
    "test_scipy_lsim": 1,
}
# The peers of each group (the chain10 group has no copy baseline: ratios to the peers only).
PEERS = (
    ("test_control_forced_response", "test_scipy_lsim"),
    ("test_chain_control_forced_response", "test_chain_scipy_lsim"),
)


def fmt_t(s: float) -> str:
    return f"{s * 1e3:.1f} ms" if s < 1 else f"{s:.3f} s"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("json")
    path = ap.parse_args().json
    with open(path, encoding="utf-8") as fh:
        data = json.load(fh)
    groups: dict[str, list[dict[str, object]]] = defaultdict(list)
    for b in data["benchmarks"]:
        groups[b["group"]].append(b)
    for gname in sorted(groups, key=lambda g: ("chain10" in g, int(float(re.sub(r".*n=", "", g))))):
        rows = groups[gname]
        by = {re.sub(r"\[.*", "", str(r["name"])): r for r in rows}
        base = by.get("test_copy_three_arrays")
        copy = None if base is None else base["stats"]["median"] / 3  # type: ignore[index]
        pair = next((p for p in PEERS if all(k in by for k in p)), ())
        peers = [by[k]["stats"]["median"] for k in pair]  # type: ignore[index]
        print(f"### {gname}\n")
        print("| benchmark | median | rounds | max rel. error | control / this | lsim / this | per array / copy |")
        print("|---|---|---|---|---|---|---|")
        for r in sorted(rows, key=lambda r: r["stats"]["median"]):  # type: ignore[index]
            name = re.sub(r"\[.*", "", str(r["name"]))
            med = r["stats"]["median"]  # type: ignore[index]
            err = r["extra_info"].get("max_rel_error")  # type: ignore[attr-defined]
            ratios = [f"{p / med:.2f}" for p in peers] if len(peers) == 2 else ["", ""]
            per = "" if copy is None or name not in ARRAYS else f"{med / ARRAYS[name] / copy:.2f}"
            err_s = "" if err is None else f"{err:.2e}"
            print(f"| `{name}` | {fmt_t(med)} | {r['stats']['rounds']} | {err_s} | {ratios[0]} | {ratios[1]} | {per} |")  # type: ignore[index]
        print()


if __name__ == "__main__":
    main()
